"""Fast DDS's settings of every participant sus makes: its nodes', and its tools' own (sus
up's, sus switch's, sus bench's), so that each announces itself as often as the nodes do
(config/fastdds.xml says why). A user's own profiles file, named in the environment, wins.
"""

import os

from sus.config import config_dir

FAST_DDS_PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
FAST_DDS_PROFILES = 'fastdds.xml'


def use_fast_dds_profiles():
    """Give the participants of this process, and of the processes it starts, sus's Fast DDS
    settings unless the environment names a profiles file. Before the first rclpy.init of
    the process: Fast DDS reads the file once, at its first participant. ConfigError if
    sus's config/ is not found."""
    os.environ.setdefault(FAST_DDS_PROFILES_VARIABLE, str(config_dir() / FAST_DDS_PROFILES))
