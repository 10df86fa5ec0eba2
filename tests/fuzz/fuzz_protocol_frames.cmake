# libFuzzer target for protocol/ (see fuzz_protocol_frames.cc); corpus in corpus/fuzz_protocol_frames/.
posecast_add_fuzzer(fuzz_protocol_frames LIBS posecast_protocol)
