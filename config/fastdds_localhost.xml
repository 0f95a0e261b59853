<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for localhost-only discovery (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
  what the tests and benchmarks use): UDPv4 on 127.0.0.1 only, no shared memory.

  scripts/_common.sh points FASTRTPS_DEFAULT_PROFILES_FILE here when the range is
  LOCALHOST, the RMW is Fast DDS, ROS_STATIC_PEERS is empty and no profile of the user's
  is set, and it then sets ROS_AUTOMATIC_DISCOVERY_RANGE to SYSTEM_DEFAULT (UAV_DISCOVERY_RANGE
  keeps LOCALHOST): under LOCALHOST rmw_fastrtps (Jazzy, participant.cpp) switches the
  profile's transports off and adds its own, shared memory and UDPv4, whatever the profile
  says; under SYSTEM_DEFAULT it leaves the participant to this profile. The scope stays the
  host: every socket is bound to 127.0.0.1, discovery is unicast to 127.0.0.1 only
  (metatraffic multicast is off because a unicast metatraffic locator is given).

  Why no shared memory. Fast DDS 2.14's shared-memory transport declares a port dead when its
  listener thread has not woken for about a second (its healthy_check_timeout_ms: the port
  watchdog of any process that has the port open, or the healthy check of one opening it),
  then removes the port and creates it again; the owner keeps listening on the removed segment
  and receives nothing more through it (eProsima/Fast-DDS#5737, #6117, ros2/rmw_fastrtps#860:
  many nodes started at once on a loaded machine). Seen in CI: of the 11 processes of a short
  Sec. 7.1 run on 2 vCPUs, ugv3's torque controller never received a message (its publisher
  was discovered, no error logged, odometry and commands reached everyone else), lockstep
  step 0 stalled and the supervisor stopped the run (exit 4). The mechanism fits that run but
  is not proven: it did not recur here in 33 runs of the same scenario (17 beside two CPU
  hogs) nor in 15 starts of 14 participants at once beside four. Loopback UDP keeps no such
  state: the kernel delivers, or the reliable protocol repairs. Measured here, Sec. 7.1 Case 2,
  one process per node, 3 runs each: lockstep wall 25.8 s and CPU 40.2 s with shared memory,
  25.6 s and 40.7 s with this profile, the same Table 2 to the last digit; realtime, 6 runs
  each: CPU 52.1 s and 51.9 s, p95 pose-to-torque latency 0 ms with both, its max 20 to 60 ms
  with shared memory and 20 to 60 ms with this profile but once 160 ms (the plant's tick,
  20 ms, is the resolution).

  Participant indices: Fast DDS announces a participant to the unicast discovery ports of
  indices 0 .. maxInitialPeersRange - 1 of each initial peer; 64 here (its default 4 left
  the 43 processes of a 20-robot graph, one process per node, never all matched).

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
      <transport_id>uav_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>64</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="uav_localhost_udp" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a unicast metatraffic locator: Fast DDS then opens no multicast discovery locator -->
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <!-- the asynchronous sender at the normal policy, whatever the process's (see the header) -->
      <builtin_controllers_sender_thread>
        <scheduling_policy>0</scheduling_policy>
      </builtin_controllers_sender_thread>
      <userTransports>
        <transport_id>uav_udp_loopback</transport_id>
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
