<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile the launcher gives the graph's nodes by default (suspension_ros/launch.py,
     graph_env), with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that rmw_fastrtps leaves the
     transports to this file: in LOCALHOST mode it appends a UDPv4 transport of its own, which binds
     0.0.0.0 and every interface. What this file sets is that mode's discovery on loopback only:
     unicast discovery to 127.0.0.1 (participant ids 0..31, as rmw_fastrtps's LOCALHOST mode probes),
     no multicast, UDP restricted to 127.0.0.1, shared memory for data. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>suspension_sil_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>suspension_sil_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="suspension_sil_loopback" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a unicast locator given: no default multicast discovery locator -->
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>suspension_sil_shm</transport_id>
        <transport_id>suspension_sil_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
