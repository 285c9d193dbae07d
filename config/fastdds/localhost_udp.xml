<?xml version="1.0" encoding="UTF-8" ?>
<!-- collabots_ros, one machine: UDP over 127.0.0.1 only, no shared memory (a process SIGKILLed while
     it holds a shared-memory port mutex can block every other process for good).
     Used with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: the LOCALHOST range makes rmw_fastrtps add a
     shared-memory transport over any profile. Discovery is unicast to 127.0.0.1: maxInitialPeersRange
     is how many participants per domain a participant probes (2 ports each, 100 stays inside the
     domain's 250-port block). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>collabots_udp_localhost</transport_id>
        <type>UDPv4</type>
        <!-- 4 MB asked (the kernel caps it at net.core.rmem_max): a process of K robot nodes takes the
             world's sensor burst for all K at each tick; at the default 208 KB, 40 robots in 2 processes
             overflowed it about 4,300 times in 10 sim s, at 4 MB not once (docs/scaling.md) -->
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>100</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="collabots_localhost_udp" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>collabots_udp_localhost</transport_id>
        </userTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
