# The C++ example client of pmtg (issue 16): Debian's libgrpc++-dev,
# libprotobuf-dev, protobuf-compiler and protobuf-compiler-grpc.
#
#   make            # builds ./build/pmtg-evaluate
#   ./build/pmtg-evaluate --target 127.0.0.1:50051 --suite figure-eight-pmtg-v1 --policy fixed
#
# The stubs are generated from ../../proto into build/ (never committed).
PROTO_DIR ?= ../../proto
BUILD     ?= build
CXX       ?= g++
# -ffp-contract=off: no fused multiply-adds, so the example policy rounds as
# the TypeScript and Python ones do.
CXXFLAGS  ?= -O2 -std=c++17 -Wall -Wextra -ffp-contract=off
PKGS      := grpc++ protobuf
CPPFLAGS  += -I$(BUILD) $(shell pkg-config --cflags $(PKGS))
LDLIBS    += $(shell pkg-config --libs $(PKGS))
GEN       := $(BUILD)/pmtg/v1/env.pb.cc $(BUILD)/pmtg/v1/env.grpc.pb.cc

all: $(BUILD)/pmtg-evaluate

$(GEN): $(PROTO_DIR)/pmtg/v1/env.proto
	mkdir -p $(BUILD)
	protoc -I$(PROTO_DIR) --cpp_out=$(BUILD) --grpc_out=$(BUILD) --plugin=protoc-gen-grpc=$$(command -v grpc_cpp_plugin) pmtg/v1/env.proto

$(BUILD)/pmtg-evaluate: evaluate.cc $(GEN)
	$(CXX) $(CXXFLAGS) $(CPPFLAGS) -o $@ evaluate.cc $(GEN) $(LDLIBS)

clean:
	rm -rf $(BUILD)

.PHONY: all clean
