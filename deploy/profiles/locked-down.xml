<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tessera locked down: UDPv4 on whitelisted interfaces only, no multicast, no
  shared memory (it would bypass the whitelist); peers are listed by address.
  As shipped it allows loopback only: every process on one host.

  For one LAN interface, copy the file, replace 127.0.0.1 in interfaceWhiteList,
  metatrafficUnicastLocatorList and defaultUnicastLocatorList with that
  interface's address, and list every host of the deployment in initialPeersList
  (docs/deploy.md, "Locked down", has the commands).

  QoS comes from one place: this file sets transports and discovery only. Every
  Tessera topic's QoS is set in code (dds/DdsContext.cc, ApplyTopicQos).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tessera_locked_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Unicast discovery probes participant ids 0..N-1 on each peer. Ids are
             given per host in creation order (one per Tessera process): a full
             deployment (four lasers, a depth sensor, fusion, gateway, tools) on
             one host needs more than the default 4. -->
        <maxInitialPeersRange>16</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tessera-locked-down" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tessera_locked_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SIMPLE</discoveryProtocol>
          </discovery_config>
          <!-- A unicast metatraffic locator and no multicast one: Fast DDS then
               neither listens on nor announces the SPDP multicast group. -->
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
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
