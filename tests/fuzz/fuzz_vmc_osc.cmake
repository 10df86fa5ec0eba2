# VMC input (server/vmc/): a datagram from a loopback sender through the OSC reader (liblo), the
# marionette decoder and driver, onto the overrides and morph weights of a default-graph
# instance that then evaluates. Corpus in corpus/fuzz_vmc_osc/: oscsend's plain messages (written
# with `oscsend file://...`), posecastd's own VMC-out bundles of a walking character, nested
# bundles and messages VMC input must ignore; fuzzed_<sha1> are libFuzzer's finds that add
# coverage (kept with -merge=1 after a 90 s run, datagram-sized ones only).
posecast_add_fuzzer(fuzz_vmc_osc LIBS posecast_vmc posecast_graph)
