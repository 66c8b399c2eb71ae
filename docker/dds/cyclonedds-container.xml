<?xml version="1.0" encoding="UTF-8"?>
<!--
  onav's Cyclone DDS 0.10 configuration inside its Docker images (docker/compose.yaml): the
  container's one interface, no multicast (unreliable across containers), unicast discovery of
  the peer named by ONAV_DDS_PEER (Cyclone expands ${...} in its configuration).
    - An agent container: ONAV_DDS_PEER=the server's host name (compose's service name).
    - The server container: ONAV_DDS_PEER left unset (its own name): it needs no list of its
      agents, it answers each agent's discovery message when it arrives, so an agent container
      that is replaced (a new address) is found again.
  The large-sample settings are those of cyclonedds.xml (explained there); the images point
  CYCLONEDDS_URI at this file.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${ONAV_DDS_INTERFACE:-eth0}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>60000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>99</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="${ONAV_DDS_PEER:-localhost}"/>
      </Peers>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
  </Domain>
</CycloneDDS>
