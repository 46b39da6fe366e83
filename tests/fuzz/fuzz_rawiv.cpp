// libFuzzer harness: the .rawiv reader (io/rawiv.h).
#include "fuzz_input.h"
#include "io/rawiv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return heartmesh::fuzz::read_as_file(data, size, ".rawiv",
                                       [](const std::filesystem::path& p) { (void)heartmesh::read_rawiv(p); });
}
