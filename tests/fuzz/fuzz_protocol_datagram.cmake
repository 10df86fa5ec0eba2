# libFuzzer target for protocol/ (see fuzz_protocol_datagram.cc); corpus in corpus/fuzz_protocol_datagram/.
posecast_add_fuzzer(fuzz_protocol_datagram LIBS posecast_protocol)
