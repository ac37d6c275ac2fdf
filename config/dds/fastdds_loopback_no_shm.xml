<?xml version="1.0" encoding="UTF-8"?>
<!--
  As fastdds_loopback.xml, without the shared-memory transport: UDPv4 on 127.0.0.1 only.
  Fast DDS 2.14 creates its shared-memory segments in /dev/shm readable by every local user
  (mode 0644, not configurable); use this file where other local users must not read the
  simulation's traffic:
    export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/dds/fastdds_loopback_no_shm.xml
    export FASTDDS_DEFAULT_PROFILES_FILE=$FASTRTPS_DEFAULT_PROFILES_FILE
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  The launcher keeps a profile file set in the environment (docs/users.md, "Network exposure").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>dct_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="dct_mount_sim_loopback_no_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>dct_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <!-- reliable writers announce their state (heartbeat) every 100 ms instead of Fast DDS's
       default 3 s: a lost sample is repaired within 0.1 s, and the wait for every subscriber's
       acknowledgement at the end of a run ends as soon as the last sample arrived (it waited for
       the next heartbeat, 2-3 s, measured; docs/lockstep.md, "The rule") -->
  <data_writer profile_name="dct_mount_sim_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
