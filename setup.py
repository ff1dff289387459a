"""Build script of the jog_prediction ROS 2 package (ament_python).

Used both by colcon (``colcon build`` runs ``setup.py egg_info build install --prefix ...
--single-version-externally-managed``) and by pip (``scripts/setup_env.sh`` installs it into ``.venv/``).
"""
import os

from setuptools import find_packages, setup

PACKAGE_NAME = 'jog_prediction'
HERE = os.path.dirname(os.path.abspath(__file__))

# The package's commands: the ONE place where executables are registered. `ros2 run jog_prediction <name>`
# finds them under lib/jog_prediction/ of a colcon install (see setup.cfg); pip puts them in .venv/bin/.
# Later issues add here: planner_node, jog-predict, jog-task, jog-analyze (and jog-play).
CONSOLE_SCRIPTS = [
    'jog-model = jog_prediction.cli.model_report:main',
    'jog-predict = jog_prediction.cli.predict:main',
    'jog-analyze = jog_prediction.cli.analyze:main',
    'jog-study = jog_prediction.cli.study:main',
    'planner_node = jog_prediction.nodes.planner_node:main',
    'jog-task = jog_prediction.cli.task_client:main',
    'jog-play = jog_prediction.cli.play:main',
]

# Directories shipped verbatim under share/jog_prediction/, walked at build time so that a new file in
# config/ or data/ is installed without editing this script. Sub-directories are preserved.
SHARED_TREES = ('config', 'data')


def _tree_data_files(top):
    """data_files entries ``(share/jog_prediction/<dir>, [files])`` for every file under ``top``."""
    entries = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(HERE, top)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.') and d != '__pycache__')
        files = sorted(f for f in filenames if not f.startswith('.') and not f.endswith('.pyc'))
        if not files:
            continue
        rel_dir = os.path.relpath(dirpath, HERE)  # setuptools wants paths relative to setup.py
        entries.append((os.path.join('share', PACKAGE_NAME, rel_dir),
                        [os.path.join(rel_dir, f) for f in files]))
    return entries


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
    ('share/' + PACKAGE_NAME, ['package.xml']),
]
for _top in SHARED_TREES:
    data_files += _tree_data_files(_top)

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    data_files=data_files,
    # The Python dependencies are pinned in requirements.txt (a venv) or come from rosdep / pip in a ROS
    # install (README.md); colcon installs with --single-version-externally-managed and ignores this.
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='jog_prediction maintainers',
    maintainer_email='maintainers@jog-prediction.invalid',
    description='Predictive dynamics of human jogging with a 55-DOF digital human (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
