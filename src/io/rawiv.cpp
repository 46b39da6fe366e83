#include "io/rawiv.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "heartmesh/error.h"

namespace heartmesh {
namespace {

uint32_t to_big(uint32_t x) {
  if constexpr (std::endian::native == std::endian::little) return __builtin_bswap32(x);
  return x;
}
void put_u32(std::ostream& os, uint32_t x) {
  x = to_big(x);
  os.write(reinterpret_cast<const char*>(&x), 4);
}
void put_f32(std::ostream& os, float f) { put_u32(os, std::bit_cast<uint32_t>(f)); }
uint32_t get_u32(std::istream& is) {
  uint32_t x = 0;
  is.read(reinterpret_cast<char*>(&x), 4);
  return to_big(x);
}
float get_f32(std::istream& is) { return std::bit_cast<float>(get_u32(is)); }

}  // namespace

void write_rawiv(const Volume& v, const std::filesystem::path& path) {
  std::ofstream os(path, std::ios::binary);
  if (!os) throw IoError("cannot open " + path.string() + " for writing");
  const auto& g = v.grid;
  for (int a = 0; a < 3; ++a) put_f32(os, static_cast<float>(g.origin[a]));
  for (int a = 0; a < 3; ++a)
    put_f32(os,
            static_cast<float>(g.origin[a] + g.spacing[a] * static_cast<double>(g.size[static_cast<size_t>(a)] - 1)));
  put_u32(os, static_cast<uint32_t>(g.voxel_count()));
  put_u32(os, static_cast<uint32_t>((g.size[0] - 1) * (g.size[1] - 1) * (g.size[2] - 1)));
  for (int a = 0; a < 3; ++a) put_u32(os, static_cast<uint32_t>(g.size[static_cast<size_t>(a)]));
  for (int a = 0; a < 3; ++a) put_f32(os, static_cast<float>(g.origin[a]));
  for (int a = 0; a < 3; ++a) put_f32(os, static_cast<float>(g.spacing[a]));
  std::vector<uint32_t> buf(v.data.size());
  for (size_t i = 0; i < buf.size(); ++i) buf[i] = to_big(std::bit_cast<uint32_t>(v.data[i]));
  os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size() * 4));
  if (!os) throw IoError("cannot write " + path.string());
}

Volume read_rawiv(const std::filesystem::path& path) {
  std::ifstream is(path, std::ios::binary);
  if (!is) throw IoError("file not found: " + path.string());
  Grid g;
  float minv[3], maxv[3];
  for (float& m : minv) m = get_f32(is);
  for (float& m : maxv) m = get_f32(is);
  const uint32_t nverts = get_u32(is);
  get_u32(is);
  for (auto& s : g.size) s = get_u32(is);
  for (int a = 0; a < 3; ++a) g.origin[a] = get_f32(is);
  for (int a = 0; a < 3; ++a) g.spacing[a] = get_f32(is);
  // The sizes' product in 64 bits (each is at most 2^32), checked against the vertex count and
  // the file's size before anything is allocated.
  uint64_t voxels = 1;
  bool overflow = false;
  for (const int64_t s : g.size) overflow |= __builtin_mul_overflow(voxels, static_cast<uint64_t>(s), &voxels);
  if (!is || overflow || voxels != nverts || voxels == 0)
    throw IoError("cannot read " + path.string() + ": corrupt .rawiv header");
  if (std::filesystem::file_size(path) < 68 + 4 * voxels)
    throw IoError("cannot read " + path.string() + ": truncated .rawiv data");
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(g.spacing[a]) || !(g.spacing[a] > 0) || !std::isfinite(g.origin[a]))
      throw IoError("cannot read " + path.string() + ": corrupt .rawiv header (spacing or origin)");
  Volume v(g);
  std::vector<uint32_t> buf(v.data.size());
  is.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(buf.size() * 4));
  if (!is) throw IoError("cannot read " + path.string() + ": truncated .rawiv data");
  for (size_t i = 0; i < buf.size(); ++i) v.data[i] = std::bit_cast<float>(to_big(buf[i]));
  return v;
}

}  // namespace heartmesh
