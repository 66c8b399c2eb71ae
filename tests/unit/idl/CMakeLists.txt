# Real Cyclone DDS on loopback (a domain and service name per test process).
onav_test(dds_test SOURCE dds_test.cpp DEPS onav_idl LABELS dds TIMEOUT 120)
