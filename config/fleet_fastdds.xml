<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of scara_fleet_simulator when FASTRTPS_DEFAULT_PROFILES_FILE names no
  profile of the user's: the participant of config/fastdds.xml (see there), and writers
  suited to a hundred 100 Hz streams.

  The writers send no heartbeat piggybacked on their data, and a periodic one every 0.5 s
  (Fast DDS: 3 s) while samples are unacknowledged. A reliable writer of a stream
  (joint_states) otherwise adds a heartbeat to every sample once its history has filled,
  and every reliable subscriber answers each with an ACKNACK: that exchange cost more than
  the publishing itself (100 arms: 0.74 CPU s per s of 1.28; with heartbeats every 0.1 s,
  0.08). Now a stream costs two heartbeats per second and subscriber, and a lost sample is
  asked for again within 0.5 s.
  Only the fleet: a writer of large fragmented messages (a trajectory of thousands of
  points) relies on those heartbeats to have lost fragments sent again at once.

  Fast DDS's sending threads (the fleet publishes asynchronously) run SCHED_BATCH (3, a
  Linux policy; the same share of the CPU, no preemption on waking). Woken for each sample
  while the writing thread still holds the writer's mutex, a sending thread retries at
  once; woken on the writer's core, it preempted the writer and spun out its time slice:
  0.05-0.07 CPU s per s for one arm, 0.10 for ten (now 0.01), 0.13-0.14 for 100 (0.09).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="scara_ros_participant" is_default_profile="true">
      <rtps>
        <builtin_controllers_sender_thread>
          <scheduling_policy>3</scheduling_policy>
        </builtin_controllers_sender_thread>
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
    <data_writer profile_name="scara_ros_fleet_writer" is_default_profile="true">
      <qos>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>500000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
