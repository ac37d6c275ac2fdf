<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the dct_mount_sim node set with the default discovery (localhost):
  DDS traffic stays on the loopback interface. The launcher sets FASTRTPS_DEFAULT_PROFILES_FILE
  and FASTDDS_DEFAULT_PROFILES_FILE to this file unless one of them is already set; an outside
  node joining the run uses the same two variables (docs/users.md, "Network exposure").
  UDPv4 is limited to 127.0.0.1 (interfaceWhiteList, Fast DDS 2.x); shared memory stays on
  (same-host only). `dct-mount-sim launch --discovery subnet` does not use this file.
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
    <transport_descriptor>
      <transport_id>dct_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="dct_mount_sim_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>dct_loopback_udp</transport_id>
        <transport_id>dct_shm</transport_id>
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
