"""ament_python / pip build of asrc_ros."""

import sys
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'asrc_ros'

DATA_FILES = [
    ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
    (f'share/{PACKAGE}', ['package.xml']),
    (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.xml') +
     glob('config/*.json')),
    (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
]
# A wheel (pip) puts console scripts in bin/, where `ros2 run` does not look; ship small
# wrappers in lib/asrc_ros/ too. colcon installs the console scripts there itself
# (setup.cfg), so it must not get the wrappers as well.
if any(cmd in sys.argv for cmd in ('bdist_wheel', 'editable_wheel')):
    DATA_FILES.append((f'lib/{PACKAGE}', glob('resource/exec/*')))

setup(
    name=PACKAGE,
    version='0.2.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=DATA_FILES,
    install_requires=['setuptools', 'numpy', 'PyYAML'],
    zip_safe=True,
    maintainer='asrc_ros developers',
    maintainer_email='asrc_ros@example.com',
    description='ASRC and ASMC for a simulated Pioneer 3 on ROS 2 Jazzy',
    license='Apache-2.0',
    python_requires='>=3.10',
    # numba: the compiled kernels (without it the same equations run as Python, slower);
    # sweep: asrc_sweep's table, progress, Dask cluster and tuning
    extras_require={'test': ['pytest', 'hypothesis'], 'fast': ['numba'],
                    'sweep': ['pyarrow', 'tqdm', 'dask', 'distributed', 'optuna']},
    entry_points={
        'console_scripts': [
            'asrc_run = asrc_ros.entry:asrc_run',
            'asrc_experiment = asrc_ros.entry:asrc_experiment',
            'asrc_controller = asrc_ros.entry:asrc_controller',
            'asrc_simulator = asrc_ros.entry:asrc_simulator',
            'asrc_composed = asrc_ros.entry:asrc_composed',
            'asrc_recorder = asrc_ros.entry:asrc_recorder',
            'asrc_live = asrc_ros.entry:asrc_live',
            'asrc_recover = asrc_ros.entry:asrc_recover',
            'asrc_analyze = asrc_ros.entry:asrc_analyze',
            'asrc_player = asrc_ros.entry:asrc_player',
            'asrc_whatif = asrc_ros.entry:asrc_whatif',
            'asrc_sweep = asrc_ros.entry:asrc_sweep',
        ],
    },
)
