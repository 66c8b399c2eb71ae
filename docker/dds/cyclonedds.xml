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
           2 MB sample is 36 datagrams and 36 fragments instead of 160 datagrams of 14,720 B
           holding 1,600 fragments of 1,344 B (Cyclone's defaults): fewer system calls and
           fewer fragments to track: a 2-3x shorter round trip (~2 -> ~0.7 ms at 480x640). -->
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
      <!-- the kernel's receive buffer of each socket. A reply arrives as one burst of
           datagrams; those that do not fit are dropped (netstat -su: RcvbufErrors). The costly
           case is a buffer a little smaller than the burst (Cyclone's default: 1 MiB requested,
           2 MiB granted, against 2.15 MB): the tail of the sample and its heartbeat are lost
           and repair waits for the next heartbeat and the NACK delay, ~200 ms. Linux caps the
           request at net.core.rmem_max and doubles it for its bookkeeping: 4 MiB gives 8 MiB
           where rmem_max >= 4 MiB, room for a 3.4 MB gt-mode observation twice over.
           min="default" accepts whatever the kernel grants, so a host with a lower rmem_max
           still starts (an explicit min above 2 x rmem_max fails participant creation with a
           bare "Error"); onav warns about it (dds::receive_buffer_warning()). -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
  </Domain>
</CycloneDDS>
