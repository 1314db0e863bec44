<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile the scara_ros entry points use when FASTRTPS_DEFAULT_PROFILES_FILE is unset.

  A participant that starts while others run sometimes misses their answer to its first
  announcement, and then learns of them only at their next periodic announcement: every 3 s
  by Fast DDS's default. Announcing every 0.5 s bounds that wait, so a restarted node is
  matched within about half a second, at the cost of one small discovery datagram per
  participant and peer each 0.5 s.

  Writers send a heartbeat every 0.1 s (Fast DDS: 3 s) while a sample is unacknowledged.
  A reliable reader delivers in order: a sample lost on the link holds back every later one
  until the writer's next heartbeat has it asked for and sent again. A service's request or
  reply, an action's goal or result is one sample (no heartbeat rides on it), so with 3 s
  one lost packet cost 3 s, and a resent request waited behind the lost one: across a link
  dropping 10 % of the UDP packets, IK calls took up to 6 s and FollowJointTrajectory goals
  up to 7.7 s, at 30 % 9 s and 23 s (clean: 2 ms and 1.4 s); with 0.1 s, at 30 %, at most
  0.8 s and 2.2 s (docs/network.md). A heartbeat and its answer are each one small datagram,
  only while something is unacknowledged.
  Set FASTRTPS_DEFAULT_PROFILES_FILE to use a profile of your own instead.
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
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
