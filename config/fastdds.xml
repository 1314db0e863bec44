<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile the scara_ros entry points use when FASTRTPS_DEFAULT_PROFILES_FILE is unset.

  A participant that starts while others run sometimes misses their answer to its first
  announcement, and then learns of them only at their next periodic announcement: every 3 s
  by Fast DDS's default. Announcing every 0.5 s bounds that wait, so a restarted node is
  matched within about half a second, at the cost of one small discovery datagram per
  participant and peer each 0.5 s.

  Writers send no heartbeat piggybacked on their data. A reliable writer of KEEP_LAST
  history (joint_states, feedback, status) otherwise adds one to every sample once its
  history has filled, and every reliable subscriber answers each with an ACKNACK: at 100 Hz
  that exchange cost more than the publishing itself (a fleet of 100 arms: 0.74 CPU s per s
  of 1.28). Lost samples are still repaired, after the periodic heartbeat (every 3 s); a
  stream's next sample supersedes them sooner. Set FASTRTPS_DEFAULT_PROFILES_FILE to use a
  profile of your own instead.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="scara_ros_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="scara_ros_writer" is_default_profile="true">
      <qos>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
    </data_writer>
  </profiles>
</dds>
