"""Shared test set-up: DDS discovery stays on this machine; ``ros``, a private ROS session."""

import os

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def ros():
    """A :class:`rosutil.RosSession` in its own ROS_DOMAIN_ID; its nodes stop afterwards."""
    from rosutil import RosSession
    session = RosSession()
    yield session
    session.close()
