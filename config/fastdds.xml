<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile the scara_ros entry points use when FASTRTPS_DEFAULT_PROFILES_FILE is unset.

  A participant that starts while others run sometimes misses their answer to its first
  announcement, and then learns of them only at their next periodic announcement: every 3 s
  by Fast DDS's default. Announcing every 0.5 s bounds that wait, so a restarted node is
  matched within about half a second, at the cost of one small discovery datagram per
  participant and peer each 0.5 s. Set FASTRTPS_DEFAULT_PROFILES_FILE to use a profile of
  your own instead.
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
  </profiles>
</dds>
