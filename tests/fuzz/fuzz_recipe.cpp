// libFuzzer harness: the recipe's JSON (pipeline.h Recipe::load, from_json, validate).
#include "fuzz_input.h"
#include "heartmesh/pipeline.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return heartmesh::fuzz::read_as_file(data, size, ".json", [](const std::filesystem::path& p) {
    const heartmesh::Recipe r = heartmesh::Recipe::load(p);
    r.validate();
    (void)r.to_json().dump();
  });
}
