# libFuzzer target for protocol/ (see fuzz_protocol_messages.cc); corpus in corpus/fuzz_protocol_messages/.
posecast_add_fuzzer(fuzz_protocol_messages LIBS posecast_protocol)
