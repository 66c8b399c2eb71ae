<?xml version="1.0" encoding="UTF-8"?>
<!--
  onav's Cyclone DDS 0.10 configuration for several hosts or containers (a template).
  Fill in:
    - NetworkInterface: the interface that reaches the other hosts (eth0, ens5, ...). Pin it:
      on a Docker host Cyclone may otherwise pick docker0 or a bridge.
    - Peers: every other host (or container) by address or name, and this one's own address
      if several onav processes share a host. Unicast discovery: multicast across containers
      and cloud networks is unreliable, so it stays off.
  Then on every host: export CYCLONEDDS_URI=file:///path/to/this.xml and give every onav
  program the same domain id. Open UDP 7400 + 250 * domain + [0, 250) between the hosts.
  See docs/PROTOCOL.md, "Across hosts and containers"; the large-sample settings are those of
  cyclonedds.xml (explained there).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>  <!-- FILL IN -->
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <!-- 65,500 B datagrams are IP-fragmented on a 1500 B MTU network. That is fine on a
           clean LAN; on a lossy one (one lost IP fragment loses the whole datagram) lower
           both, e.g. MaxMessageSize 8972B / FragmentSize 8000B with jumbo frames, or
           1456B / 1344B (Cyclone's defaults are 14720B / 1344B). -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>60000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>99</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="server-host"/>  <!-- FILL IN: one Peer per other host -->
        <Peer address="agent-host"/>   <!-- FILL IN -->
      </Peers>
    </Discovery>
    <Internal>
      <!-- capped by net.core.rmem_max (see cyclonedds.xml); raise it on the hosts with
           sysctl -w net.core.rmem_max=8388608 for more headroom with several agents -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
  </Domain>
</CycloneDDS>
