<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST with many processes.

  With localhost-only discovery rmw_fastrtps turns multicast off and gives every
  participant the initial peer 127.0.0.1 without a port; Fast DDS then announces
  itself to the unicast discovery ports of participant indices 0 .. maxInitialPeersRange-1
  only, and that range defaults to 4. Measured here: the 43 processes of a 20-robot
  graph (one process per node) never all matched (the plant kept waiting for some
  robots); with this profile (range 64) the same run completes.

  scripts/_common.sh points FASTRTPS_DEFAULT_PROFILES_FILE here when
  ROS_AUTOMATIC_DISCOVERY_RANGE is LOCALHOST, the RMW is Fast DDS and no profile file
  is set already. Transports as Fast DDS's builtin ones (shared memory + UDPv4),
  only the range differs.

  Writers announce (heartbeat) every 0.1 s instead of Fast DDS's 3 s, as in
  config/fastdds_default.xml (see there: a reader that missed samples, e.g. a process
  paused or starved, delivered nothing for up to 3 s after it came back).

  Fast DDS's asynchronous sender thread (dds.asyn, the builtin flow controller: resends, late
  joiners, what a synchronous write could not send) runs at the normal policy (SCHED_OTHER)
  even in a process started under SCHED_FIFO (the control-rt-priority option of
  run_scenario.sh and run_host.sh). Its loop (Fast DDS 2.14) retries at once, without waiting, while a
  writer's mutex is held by another thread (ros2/rmw_fastrtps#666). Under SCHED_FIFO that
  thread never yields to the holder, a thread of its own process at the same priority: seen
  here, the broadcaster's and a controller's dds.asyn spun at 100 % on both cores for 20 min,
  the run never reached Task 2, and everything at normal priority (supervisor, recorder)
  starved. At the normal policy every SCHED_FIFO thread preempts it, the holder included.
  The graph's own writes are synchronous (rmw_fastrtps's default): they stay at the
  process's priority.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>uav_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>uav_udp_peers64</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>64</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="uav_localhost_many_peers" is_default_profile="true">
    <rtps>
      <!-- the asynchronous sender at the normal policy, whatever the process's (see the header) -->
      <builtin_controllers_sender_thread>
        <scheduling_policy>0</scheduling_policy>
      </builtin_controllers_sender_thread>
      <userTransports>
        <transport_id>uav_shm</transport_id>
        <transport_id>uav_udp_peers64</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="uav_localhost_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
