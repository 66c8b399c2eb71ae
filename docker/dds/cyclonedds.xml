<?xml version="1.0" encoding="UTF-8"?>
<!--
  onav's default Cyclone DDS 0.10 configuration: one host, loopback only.
  Every onav program uses it when CYCLONEDDS_URI is unset (idl/dds.h, ensure_config()); set
  CYCLONEDDS_URI to use another one (cyclonedds-multihost.xml for several hosts or containers).
  docs/PROTOCOL.md, "Configuration", has the measurements behind each setting.
  Units are case-sensitive: B, kB, KiB, MB, MiB (not KB); a bad unit fails participant creation
  with a bare "Error".
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <!-- loopback only: without this Cyclone picks eth0 and multicasts on it -->
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <!-- large samples (an observation is 2,150,400 B at 480x640): UDP datagrams of up to
           65,500 B (one datagram fits lo's 64 KiB MTU) carrying fragments of 60,000 B, so a
           2 MB sample is 36 datagrams instead of ~150 of 14,720 B with 1,344 B fragments: fewer
           packets to lose when the receiver's socket buffer fills, fewer to acknowledge and
           repair. Defaults: 14720 B and 1344 B. -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>60000B</FragmentSize>
    </General>
    <Discovery>
      <!-- unicast discovery on this host: one port pair per participant; the default allows 9
           participants per host, an evaluation with its tests and agents needs more -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>99</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="localhost"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- the kernel's receive buffer for each socket: a reply arrives as one burst, and
           packets that do not fit are dropped (RcvbufErrors) and repaired only after a NACK
           delay (~100-200 ms stalls). Linux caps the request at net.core.rmem_max (4 MiB on
           Debian's default here) and doubles it for its bookkeeping, so 4 MiB gives 8 MiB
           effective, room for three 2 MB bursts. min="default" accepts whatever the kernel
           grants (an explicit min above rmem_max would make participant creation fail). -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
    <Sizing>
      <!-- Cyclone's own buffer for reassembling received fragments; with the default 1 MiB a
           2 MB sample spans several buffers and is slowed down -->
      <ReceiveBufferSize>8MiB</ReceiveBufferSize>
    </Sizing>
  </Domain>
</CycloneDDS>
