<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on the loopback interface only, for the nodes of `mpdm node` and the tests.
     No multicast: discovery is unicast to 127.0.0.1, probing the participant indices
     0..MaxAutoParticipantIndex (each process takes the first free index, so up to 32 processes
     per domain can run at once, e.g. parallel ctest jobs; separate domains use separate ports).
     Used by default unless CYCLONEDDS_URI is set (docs/dds.md). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
