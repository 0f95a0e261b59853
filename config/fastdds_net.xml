<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the graph split across hosts (scripts/run_host.sh, docs/multihost.md).

  * UDPv4 only, shared memory off (useBuiltinTransports false): every message between two
    processes goes over the network stack, also between the processes of one host, so a
    link cut (ip link set DEV down, a Wi-Fi drop) really cuts, and the test bed of network
    namespaces on one machine behaves as separate machines would.
  * Discovery lease 4 s, announced every 1 s (Fast DDS defaults: 20 s and 3 s): a host whose
    processes died is forgotten by the others within 4 s (its restart is not taken for a
    duplicate for long: the supervisors' duplicate check waits 10 s), and a host whose link
    came back after its lease ran out is rediscovered within about 1 s. A link down for
    less than the lease keeps every match: reliable writers then resend what the reader
    missed (up to their history depth, 10) when it comes back.

  run_host.sh points FASTRTPS_DEFAULT_PROFILES_FILE here unless a profile is set already or
  given with fastdds-profile. Discovery: simple (multicast on the subnet), or a discovery
  server through ROS_DISCOVERY_SERVER (run_host.sh discovery HOST:PORT), which this profile
  leaves to the environment.

  * Non-blocking sends: with a link down a socket's send buffer fills, and a blocking
    sendto stalled the whole process (measured: a robot's plant published no odometry
    for 2.8 s of a 5 s cut, on its own host); now what does not fit is dropped, and the
    reliable protocol resends it.
  * Writers announce (heartbeat) every 0.1 s (default 3 s): after a short cut a reader
    learns at once what it missed and is given it, or told it is gone, and delivers the
    fresh samples behind it (measured before: up to 0.55 s until the first fresh leader
    state after a 0.5 s cut).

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
      <transport_id>uav_udp_only</transport_id>
      <type>UDPv4</type>
      <non_blocking_send>true</non_blocking_send>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="uav_net_udp_only" is_default_profile="true">
    <rtps>
      <!-- the asynchronous sender at the normal policy, whatever the process's (see the header) -->
      <builtin_controllers_sender_thread>
        <scheduling_policy>0</scheduling_policy>
      </builtin_controllers_sender_thread>
      <userTransports>
        <transport_id>uav_udp_only</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>4</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>1</sec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="uav_net_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
