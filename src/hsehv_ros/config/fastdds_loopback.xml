<?xml version="1.0" encoding="UTF-8" ?>
<!--
  hsehv: Fast DDS transports on loopback only (scripts/env.sh exports FASTDDS_DEFAULT_PROFILES_FILE
  and, for a Jazzy Fast DDS 2, FASTRTPS_DEFAULT_PROFILES_FILE to this file; with it ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT). ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone
  keeps discovery datagrams on 127.0.0.1 but still binds UDP sockets on 0.0.0.0 and on every
  address of the machine; with this profile every UDP socket of a node is bound to 127.0.0.1.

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
