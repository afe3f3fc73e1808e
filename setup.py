"""The sus ROS 2 package (ament_python), also pip-installable into a plain venv."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'sus'

# The one place where dependency ranges are set. rclpy and the message packages come from
# the ROS 2 install under colcon, or from the PyPI wheels in the ``ros`` extra under pip.
REQUIRES = [
    'numpy>=1.26,<3',
    'scipy>=1.11,<2',
    'numba>=0.60,<1',
    'PyYAML>=6,<7',
    'matplotlib>=3.8,<4',
    'mcap>=1.1,<2',
    'rosbags>=0.10,<0.12',
    'mcap-ros2-support>=0.5,<1',
    'Markdown>=3.5,<4',
    # How an installed sus finds its share/sus (config/), as ROS finds a package's files.
    'ros-ament-index-python>=1.8,<2',
]
EXTRAS = {
    'ros': ['ros-jazzy-rclpy[fastrtps]>=7.1,<8', 'ros-jazzy-common-interfaces>=5,<6'],
    # Parquet tables and a dask.distributed cluster for ``sus sweep``.
    'study': ['pyarrow>=14', 'distributed>=2024.1'],
    'test': ['pytest>=8,<10', 'pytest-rerunfailures>=14,<17', 'pytest-xdist>=3.5,<4',
             'hypothesis>=6,<7', 'colcon-common-extensions>=0.3,<1', 'colcon-ros>=0.5,<1'],
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['sus', 'sus.*', 'sus_plant', 'sus_plant.*',
                                    'sus_controller', 'sus_controller.*', 'sus_road',
                                    'sus_road.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + PACKAGE + '/config/suites', glob('config/suites/*.yaml')),
        ('share/' + PACKAGE + '/config/studies', glob('config/studies/*.yaml')),
        ('share/' + PACKAGE + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + PACKAGE + '/config/plotjuggler', glob('config/plotjuggler/*.xml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    install_requires=REQUIRES,
    extras_require=EXTRAS,
    python_requires='>=3.11',
    zip_safe=True,
    maintainer='sus developers',
    maintainer_email='sus@example.org',
    description='Real-time semi-active suspension emulator for an 8x8 vehicle on ROS 2',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sus = sus.cli.main:main',
            'recorder = sus.nodes.entry:recorder',
            'player = sus.cli.play:player',
            'road = sus.nodes.entry:road',
            'plant = sus.nodes.entry:plant',
            'controller = sus.nodes.entry:controller',
        ],
    },
)
