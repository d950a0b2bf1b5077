<?xml version="1.0" encoding="UTF-8" ?>
<!--
  hsehv: Fast DDS receive sockets on loopback (scripts/env.sh exports FASTDDS_DEFAULT_PROFILES_FILE
  and, for a Jazzy Fast DDS 2, FASTRTPS_DEFAULT_PROFILES_FILE to this file, with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the network rule). LOCALHOST alone keeps every datagram
  on 127.0.0.1 but binds the DDS ports on 0.0.0.0; with this profile they are bound to 127.0.0.1.
  Under LOCALHOST rmw_fastrtps adds a UDPv4 transport of its own (no interface restriction) after
  loading this file: its two send sockets, one on 0.0.0.0 and one on each other address, remain.

  - udp_loopback: UDPv4 restricted to 127.0.0.1; discovery by unicast to the participant ports on
    127.0.0.1 (initial peers, no multicast locators: metatraffic unicast on 127.0.0.1);
  - shm: shared memory between processes of this machine (no socket; as in Fast DDS's default),
    which carries the user data between local processes (no user locator list is given, so Fast DDS
    announces its shared-memory locators as well as the UDP one);
  - no builtin transports, so Fast DDS adds no UDP transport on every interface.
  See docs/setup.md (Network) for what remains.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hsehv_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>shm</transport_id>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
