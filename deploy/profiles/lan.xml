<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tessera on a LAN: UDPv4 with 4 MiB socket buffers between hosts, shared memory
  between the processes of one host, multicast discovery (the RTPS default).

  Load it with the profile option of every tessera command, or name it in
  FASTRTPS_DEFAULT_PROFILES_FILE (the exact commands: docs/deploy.md; XML comments
  cannot hold a double dash).

  QoS comes from one place: this file sets transports and discovery only. Every
  Tessera topic's QoS (reliability, durability, history, limits) is set in code
  (dds/DdsContext.cc, ApplyTopicQos) whatever a profile says, so publisher,
  subscriber and topic profiles here would change nothing. Every process of one
  deployment must use the same domain and compatible transports.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <!-- Samples of hundreds of KB are lost with the kernel's default buffers
             (measured: docs/deploy.md). -->
        <transport_id>tessera_lan_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <!-- Used only between participants that Fast DDS finds on the same host.
             4 MiB segments: 610 MB/s against 130-170 MB/s with the default 512 KB. -->
        <transport_id>tessera_lan_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tessera-lan" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>tessera_lan_shm</transport_id>
          <transport_id>tessera_lan_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <!-- Multicast SPDP on 239.255.0.1: every host needs a route for
                 224.0.0.0/4 on the LAN interface. -->
            <discoveryProtocol>SIMPLE</discoveryProtocol>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
