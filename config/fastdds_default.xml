<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the graph on one host (scripts/_common.sh exports it when the RMW is
  Fast DDS, no profile file is set already and discovery is not localhost-only, for which
  config/fastdds_localhost.xml has the same writer settings). Participants keep Fast DDS's
  defaults (builtin transports: shared memory + UDPv4, multicast discovery).

  Writers announce (heartbeat) every 0.1 s instead of Fast DDS's 3 s. Measured here
  (/tmp-style probe: a 50 Hz reliable keep-last-1000 writer, as the graph's recorded topics
  have, and a keep-last-10 reader SIGSTOPped for 3 s): with the default 3 s the reader
  delivered nothing for up to 2.4 s more after SIGCONT and then skipped to fresh samples
  (in a Sec. 7.1 realtime run the leader tracked a 2.5 s old shape's Task-2 time, then its
  reference jumped 12.6 m); with 0.1 s the first fresh sample came within 0.1 s. The cost
  is one small heartbeat per writer and 0.1 s (the graph's writers publish every 0.02 s).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="uav_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
