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
