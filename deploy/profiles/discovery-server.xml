<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tessera with a Fast DDS discovery server: no multicast at all. Every process is a
  client of one server, started from Debian's fastdds-tools:

    fastdds discovery -i 0 -l 0.0.0.0 -p 11811

  Two participant profiles:
  - tessera-discovery-client (the default): the server at 127.0.0.1:11811, the
    documented default, for a server on the same host.
  - tessera-discovery-env: the servers in ROS_DISCOVERY_SERVER, Fast DDS's own
    variable (ADDRESS:PORT for server id 0; ';'-separated for several), for a
    server on another host, e.g. ROS_DISCOVERY_SERVER=10.0.0.5:11811. Fast DDS
    turns a SIMPLE participant into a client of those servers when the variable
    is set; without it this profile falls back to multicast discovery. Fast DDS
    2.9 does not expand variables inside XML, hence the second profile.
  The exact commands are in docs/deploy.md (XML comments cannot hold a double dash).

  The server's GUID prefix 44.53.00.5f.45.50.52.4f.53.49.4d.41 is the one
  fastdds discovery -i 0 takes (byte 2 is the server id).

  QoS comes from one place: this file sets transports and discovery only. Every
  Tessera topic's QoS is set in code (dds/DdsContext.cc, ApplyTopicQos).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tessera_ds_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tessera-discovery-client" is_default_profile="true">
      <rtps>
        <!-- UDP only: the server and its clients usually sit on different hosts. -->
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tessera_ds_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>127.0.0.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <!-- How often a client pings a server it has not matched yet. -->
            <clientAnnouncementPeriod>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </clientAnnouncementPeriod>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <participant profile_name="tessera-discovery-env">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tessera_ds_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SIMPLE</discoveryProtocol>
            <clientAnnouncementPeriod>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </clientAnnouncementPeriod>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
