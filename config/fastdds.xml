<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS settings of every sus node (sus.nodes.main.run_node sets
     FASTRTPS_DEFAULT_PROFILES_FILE to this file unless the environment names one).
     A reliable sample lost on the way (a full shared-memory buffer) is sent again once its
     writer's heartbeat tells the reader it is missing: every 3 s by default, longer than a
     lockstep step waits (command_timeout_s). Every 20 ms here. ROS QoS still applies. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="sus_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
