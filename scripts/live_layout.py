#!/usr/bin/env python3
"""
Write the Foxglove layout of the live view, ``config/asrc_live.json`` (foxglove.layouts).

    .venv/bin/python scripts/live_layout.py [OUT]       # default: config/asrc_live.json

The paper's figures as panels, on the topics ``asrc_live`` serves and ``asrc_recorder``
writes (the default namespace): Fig. 2, E_p and ||tau|| (``/live/tracking``); Fig. 3, ASMC's
gain K (``/live/law.k``, when the controller runs ASMC); Fig. 4, ASRC's theta_hat_0,
theta_hat_1, gamma, rho_hat (``/live/law``), with the gain changes as points
(``/live/parameter_changes``); the 3D view (the URDF of ``/robot_description`` moved by
``/joint_states``, the frames of ``/live/transforms``, the paths, payload and arm of
``/live/scene``, the paths the last ``~/preview`` predicted); the window's figures; the
Parameters panel. test/test_live.py checks that
every topic and field named here is served and recorded.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / 'config' / 'asrc_live.json'


def plot(title: str, series, y_label: str, points: bool = False) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=value, label=label, show_line=False if points else None)
               for value, label in series],
        show_legend=True, legend_display='top', y_axis_label=y_label,
        time_window_mode='sliding', following_view_width=60.0))


def layout() -> fl.Layout:
    """Return the live view's layout."""
    fig2 = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot('Fig. 2: E_p', [
            ('/live/tracking.e_p', 'E_p [m]'),
            ('/live/tracking.rms_ep', 'RMS E_p over the window [m]')], 'm')),
        fl.SplitItem(content=plot('Fig. 2: ||tau||', [
            ('/live/tracking.norm_tau', '||tau|| [N m]'),
            ('/live/tracking.rms_tau', 'RMS ||tau|| over the window [N m]')], 'N m')),
    ])
    gains = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot('Fig. 3: ASMC gain K', [('/live/law.k', 'K')], 'K')),
        fl.SplitItem(content=plot('Fig. 4: ASRC gains', [
            ('/live/law.theta_hat_0', 'theta_hat_0'), ('/live/law.theta_hat_1', 'theta_hat_1'),
            ('/live/law.gamma', 'gamma'), ('/live/law.rho_hat', 'rho_hat')], "the law's units")),
        fl.SplitItem(proportion=0.6, content=plot('Gain changes (varpi)', [
            ('/live/parameter_changes{name=="asrc.varpi"}.new_value_double', 'asrc.varpi')],
            'value', points=True)),
    ])
    scene = fl.ThreeDeePanel(title='3D: the robot, its frames and paths', config=fl.ThreeDeeConfig(
        follow_tf='base_link',
        layers={
            'grid': fl.BaseRendererGridLayerSettings(instance_id='grid', size=10.0,
                                                     divisions=20),
            'robot': fl.BaseRendererUrdfLayerSettings(
                instance_id='robot', label='robot_description', source_type='topic',
                topic='/robot_description',
                control_mode='jointStates', joint_states_topic='/joint_states'),
        },
        topics={'/live/scene': fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                # the last ~/preview's predictions (nav_msgs/Path): the current values, the
                # candidate's
                '/asrc_controller/preview/current': fl.BaseRendererPosesTopicSettings(
                    visible=True, type='line', line_width=0.02,
                    gradient=('#9e9e9eff', '#9e9e9eff')),
                '/asrc_controller/preview/candidate': fl.BaseRendererPosesTopicSettings(
                    visible=True, type='line', line_width=0.02,
                    gradient=('#ff9800ff', '#ff9800ff'))},
        scene=fl.BaseRendererSceneSettings(transforms=fl.BaseRendererTransforms(
            show_label=True, axis_size=0.15)),
    ))
    figures = fl.RawMessagesPanel(title='The window: /live/tracking',
                                  config=fl.RawMessagesConfig(topic_path='/live/tracking'))
    left = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(proportion=2.0, content=scene),
        fl.SplitItem(content=fl.SplitContainer(direction='row', items=[
            fl.SplitItem(content=fl.ParametersPanel(title='Parameters')),
            fl.SplitItem(content=figures)])),
    ])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=1.2, content=left),
        fl.SplitItem(content=fig2),
        fl.SplitItem(content=gains),
    ]))


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else OUT
    out.write_text(json.dumps(json.loads(layout().to_json()), indent=2) + '\n')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
