# Graph files: bytes as TOML loaded against the synthetic test rig (tests/anim/graph_test_rig.h);
# a graph that loads is also instantiated and run with extreme inputs. The bytes also go through
# the expression compiler on their own.
posecast_add_fuzzer(fuzz_graph LIBS posecast_graph)
