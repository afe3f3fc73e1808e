<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS settings of every participant sus makes, its nodes' and its tools' (sus.fast_dds
     sets FASTRTPS_DEFAULT_PROFILES_FILE to this file unless the environment names one).
     A reliable sample lost on the way (a full shared-memory buffer) is sent again once its
     writer's heartbeat tells the reader it is missing: every 3 s by default, longer than a
     lockstep step waits (command_timeout_s). Every 20 ms here. ROS QoS still applies.
     A participant that starts beside a running node is often (a third of the tries on
     localhost) not answered at once: it learns of the node at the node's next periodic
     announcement, 3 s by default, later than `sus up` waits to see another run on its
     domain. Every 0.5 s here: a waiting plant was seen within 0.01-0.91 s (12 tries)
     instead of 0.01-3.0 s (16 tries of a plain node).
     A process killed (SIGKILL, a crash) is forgotten by the others only when its lease
     runs out, 20 s by default. Until then every message to its readers costs the writer a
     failed try at the dead process's shared-memory port: a plant missed 800 steps a second.
     5 s here, ten announcements, so that a process starved of CPU for a while is kept. Not
     shorter: each lease, every participant checks every other one's in its event thread,
     and Fast DDS 2.14 can deadlock when that check meets the deletion of an endpoint
     (eProsima/Fast-DDS#6502, seen once here with a 2 s lease).
     Fast DDS writes its log lines, errors among them, to the standard output by default:
     a tool's output is its data (the JSON scorecard of sus bench once began with a DDS
     error). To the standard error here, all of them. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="sus_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>5</sec>
              <nanosec>0</nanosec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <publisher profile_name="sus_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>20000000</nanosec>
        </heartbeatPeriod>
      </times>
    </publisher>
  </profiles>
  <log>
    <use_default>FALSE</use_default>
    <consumer>
      <class>StdoutErrConsumer</class>
      <property>
        <name>stderr_threshold</name>
        <value>Log::Kind::Info</value>
      </property>
    </consumer>
  </log>
</dds>
