<?xml version="1.0" encoding="UTF-8" ?>
<!-- collabots_ros, several hosts: UDP on every interface, no shared memory (peers on other hosts
     cannot use it, and a SIGKILLed process can leave its port mutex locked). Discovery stays Fast DDS's
     default (SIMPLE, multicast 239.255.0.1) unless ROS_DISCOVERY_SERVER names a discovery server.
     Used with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>collabots_udp</transport_id>
        <type>UDPv4</type>
        <!-- 4 MB asked (the kernel caps it at net.core.rmem_max): a process of K robot nodes takes the
             world's sensor burst for all K at each tick; at the default 208 KB, 40 robots in 2 processes
             overflowed it about 4,300 times in 10 sim s, at 4 MB not once (docs/scaling.md) -->
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="collabots_network_udp" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>collabots_udp</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
