<?xml version="1.0" encoding="UTF-8"?>
<!--
Fast DDS (the default RMW of ROS 2 Jazzy) on the loopback interface only.

scripts/flexlink and the test harness put this file in FASTRTPS_DEFAULT_PROFILES_FILE (the
name Fast DDS 2.x, Jazzy's, reads) and FASTDDS_DEFAULT_PROFILES_FILE (Fast DDS 3.x) of the
processes they start when the discovery range asked for is LOCALHOST, and set
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET with it: with LOCALHOST, Jazzy's rmw_fastrtps appends
its own UDPv4 transport, one without an interface whitelist, and a shared-memory transport to
whatever a profile declares, and that UDPv4 transport binds sockets on 0.0.0.0 and on every
interface. SUBNET leaves the participant to this profile, which does what LOCALHOST means, and
no more:
- one UDPv4 transport, whitelisted to 127.0.0.1, and shared memory (which opens no socket)
  for large messages between processes; no built-in transports. Shared memory has a cost:
  opening a port to a node that joins the domain runs a health check that can hold up the
  participant's sends for 1/3 s (docs/design/shaper_performance.md). Without it the replay
  test failed once in six suite runs on the 2-core machine (a run of late messages; cause not
  checked), so it stays;
- discovery by unicast to 127.0.0.1 only: the metatraffic unicast locator is 127.0.0.1, so no
  multicast locator is created, and 127.0.0.1 is the initial peer, tried for 32 participant
  indices (the number rmw_fastrtps uses for LOCALHOST: each ROS process on the host is one
  participant, and one past the range would never be discovered).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>flexlink_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>flexlink_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="flexlink_loopback" is_default_profile="true">
      <rtps>
        <builtin>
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
        <!-- Shared memory first, as in Fast DDS's built-in set and rmw_fastrtps's LOCALHOST
             set: the first transport that can reach a peer carries the data. -->
        <userTransports>
          <transport_id>flexlink_shm</transport_id>
          <transport_id>flexlink_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
