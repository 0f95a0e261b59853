<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the graph on one host (scripts/_common.sh exports it when the RMW is
  Fast DDS, no profile file is set already and discovery is not localhost-only, for which
  config/fastdds_localhost.xml has the same writer settings). Participants keep Fast DDS's
  defaults (builtin transports: shared memory + UDPv4, multicast discovery) but one thread's policy.

  Writers announce (heartbeat) every 0.1 s instead of Fast DDS's 3 s. Measured here
  (/tmp-style probe: a 50 Hz reliable keep-last-1000 writer, as the graph's recorded topics
  have, and a keep-last-10 reader SIGSTOPped for 3 s): with the default 3 s the reader
  delivered nothing for up to 2.4 s more after SIGCONT and then skipped to fresh samples
  (in a Sec. 7.1 realtime run the leader tracked a 2.5 s old shape's Task-2 time, then its
  reference jumped 12.6 m); with 0.1 s the first fresh sample came within 0.1 s. The cost
  is one small heartbeat per writer and 0.1 s (the graph's writers publish every 0.02 s).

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
  <participant profile_name="uav_default_participant" is_default_profile="true">
    <rtps>
      <!-- the asynchronous sender at the normal policy, whatever the process's (see the header) -->
      <builtin_controllers_sender_thread>
        <scheduling_policy>0</scheduling_policy>
      </builtin_controllers_sender_thread>
    </rtps>
  </participant>
  <data_writer profile_name="uav_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
