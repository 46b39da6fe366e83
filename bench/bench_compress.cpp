// The .vtu arrays' compression (src/io/vtk_xml.h: libdeflate, level 1, 1 MiB blocks) against
// zlib, the library VTK itself uses, at the same block size, one core, on a run's mesh: the
// points and connectivity of a .vtu, compressed and timed per library and level.
// Run: build/bench/bench_compress OUT/blood.vtu
#include <libdeflate.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "io/vtk_xml.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: bench_compress MESH.vtu\n");
    return 2;
  }
  heartmesh::vtkxml::Reader r(argv[1]);
  std::vector<std::byte> data = r.named("");
  const std::vector<std::byte> conn = r.named("connectivity");
  data.insert(data.end(), conn.begin(), conn.end());
  const size_t block = heartmesh::vtkxml::kBlockBytes;
  std::printf("%s: points and connectivity, %.1f MB raw, blocks of %zu kB, one core\n", argv[1], data.size() / 1e6,
              block / 1024);
  std::vector<unsigned char> out(compressBound(block) + 1024);
  for (int level : {1, 6}) {
    const auto t0 = std::chrono::steady_clock::now();
    size_t zlib_bytes = 0;
    for (size_t o = 0; o < data.size(); o += block) {
      uLongf n = out.size();
      compress2(out.data(), &n, reinterpret_cast<const Bytef*>(data.data()) + o, std::min(block, data.size() - o),
                level);
      zlib_bytes += n;
    }
    const double zlib_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto t1 = std::chrono::steady_clock::now();
    libdeflate_compressor* c = libdeflate_alloc_compressor(level);
    size_t deflate_bytes = 0;
    for (size_t o = 0; o < data.size(); o += block)
      deflate_bytes +=
          libdeflate_zlib_compress(c, data.data() + o, std::min(block, data.size() - o), out.data(), out.size());
    libdeflate_free_compressor(c);
    const double deflate_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    std::printf("level %d: zlib %.1f MB in %.2f s; libdeflate %.1f MB in %.2f s (%.1fx faster)\n", level,
                zlib_bytes / 1e6, zlib_s, deflate_bytes / 1e6, deflate_s, zlib_s / deflate_s);
  }
}
