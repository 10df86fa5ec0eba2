// The stream's sender and receiver (protocol/stream_sender.h, stream_receiver.h) through both
// frame sinks: what one writes the other reads back exactly, with pieces, loss and reordering.
#include <gtest/gtest.h>
