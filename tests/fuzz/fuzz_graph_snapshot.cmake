# Graph-instance snapshots (anim/graph/snapshot.h): bytes restored into an instance of the
# default graph; a restore that succeeds must re-encode to the same bytes and keep running.
# Corpus in corpus/fuzz_graph_snapshot/ (real snapshots from several ticks plus damaged ones).
posecast_add_fuzzer(fuzz_graph_snapshot LIBS posecast_graph)
