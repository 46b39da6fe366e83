// libFuzzer harness: the .vtu reader of our own tetrahedral meshes (mesh_io.h read_vtu,
// read_vtu_array), which `--from report` uses.
#include "fuzz_input.h"
#include "heartmesh/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return heartmesh::fuzz::read_as_file(data, size, ".vtu", [](const std::filesystem::path& p) {
    (void)heartmesh::read_vtu(p);
    (void)heartmesh::read_vtu_array(p, "fiber");
  });
}
