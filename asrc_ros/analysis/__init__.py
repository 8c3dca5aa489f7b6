"""Offline analysis of recorded runs: reading bags, the paper's figures, Table 3 and a report.

Needs rosbags (bags) and matplotlib (figures); the core stays numpy-only.
"""
