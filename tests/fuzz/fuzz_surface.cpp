// libFuzzer harness: the surface readers (surface.h read_surface): PLY (ASCII and binary), OFF,
// OBJ and STL (ASCII and binary), the format chosen by the input's first byte.
#include "fuzz_input.h"
#include "heartmesh/surface.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* kExt[] = {".ply", ".off", ".obj", ".stl"};
  return heartmesh::fuzz::read_as_file(data + 1, size - 1, kExt[data[0] % 4],
                                       [](const std::filesystem::path& p) { (void)heartmesh::read_surface(p); });
}
