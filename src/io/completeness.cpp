#include "io/completeness.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

#include "heartmesh/error.h"

namespace heartmesh {
namespace fs = std::filesystem;
namespace {

std::string read_all(const fs::path& p) {
  std::ifstream is(p, std::ios::binary | std::ios::ate);
  std::string bytes(static_cast<size_t>(std::max<std::streamoff>(0, is.tellg())), '\0');
  is.seekg(0);
  is.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<size_t>(is.gcount()));
  return bytes;
}

/// The first `n` inflated bytes of a gzip stream (fewer if it is shorter).
std::string inflate_prefix(const std::string& gz, size_t n) {
  z_stream zs{};
  std::string out(n, '\0');
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) return {};
  zs.next_in = reinterpret_cast<unsigned char*>(const_cast<char*>(gz.data()));
  zs.avail_in = static_cast<uInt>(std::min<size_t>(gz.size(), 1 << 30));
  zs.next_out = reinterpret_cast<unsigned char*>(out.data());
  zs.avail_out = static_cast<uInt>(n);
  while (zs.avail_out > 0 && inflate(&zs, Z_NO_FLUSH) == Z_OK) {
  }
  out.resize(n - zs.avail_out);
  inflateEnd(&zs);
  return out;
}

[[noreturn]] void truncated(const fs::path& p, const std::string& why) {
  throw IoError("cannot read " + p.string() + ": truncated file (" + why + ")");
}

/// Inflates [data, data + n) (zlib or gzip, auto-detected) and returns the decompressed size;
/// `complete` says whether the stream reached its end marker.
uint64_t inflated_size(const unsigned char* data, size_t n, bool& complete) {
  z_stream zs{};
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) return 0;
  std::vector<unsigned char> out(1 << 20);
  zs.next_in = const_cast<unsigned char*>(data);
  zs.avail_in = static_cast<uInt>(n);
  uint64_t total = 0;
  int rc = Z_OK;
  complete = false;
  while (rc == Z_OK) {
    zs.next_out = out.data();
    zs.avail_out = static_cast<uInt>(out.size());
    rc = inflate(&zs, Z_NO_FLUSH);
    total += out.size() - zs.avail_out;
    if (rc == Z_STREAM_END) complete = true;
    if (rc == Z_BUF_ERROR && zs.avail_in == 0) break;
  }
  inflateEnd(&zs);
  return total;
}

/// More bytes than any file holds, and small enough that sums of two stay within uint64_t.
constexpr uint64_t kPastAnyFileBytes = uint64_t{1} << 50;

uint64_t nifti_offset(const std::string& header) {
  if (header.size() < 112) return 352;
  int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, header.data(), 4);
  if (sizeof_hdr != 348 && __builtin_bswap32(static_cast<uint32_t>(sizeof_hdr)) != 348) return 352;  // NIfTI-2: skip
  uint32_t raw;
  std::memcpy(&raw, header.data() + 108, 4);
  if (sizeof_hdr != 348) raw = __builtin_bswap32(raw);
  float off;
  std::memcpy(&off, &raw, 4);
  // An offset past any file (or not a number) stays within uint64_t: the file is then short.
  if (!(off >= 348)) return 352;
  return off < static_cast<float>(kPastAnyFileBytes) ? static_cast<uint64_t>(off) : kPastAnyFileBytes;
}

/// Voxel data bytes a NIfTI-1 header promises, on disk: dim[1..dim[0]] times bitpix / 8 (the
/// ImageIO's size is in memory, which differs when it rescales integers to float: scl_slope /
/// scl_inter, common in CT). `fallback` when the header is not NIfTI-1.
uint64_t nifti_data_bytes(const std::string& header, uint64_t fallback) {
  if (header.size() < 112) return fallback;
  int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, header.data(), 4);
  const bool swap = sizeof_hdr != 348;
  if (swap && __builtin_bswap32(static_cast<uint32_t>(sizeof_hdr)) != 348) return fallback;
  const auto i16 = [&](size_t at) {
    uint16_t v;
    std::memcpy(&v, header.data() + at, 2);
    return static_cast<int16_t>(swap ? __builtin_bswap16(v) : v);
  };
  const int16_t n = i16(40), bitpix = i16(72);
  if (n < 1 || n > 7 || bitpix <= 0 || bitpix % 8) return fallback;
  uint64_t count = 1;
  for (int a = 1; a <= n; ++a) {
    const int16_t d = i16(40 + 2 * static_cast<size_t>(a));
    if (d < 1) return fallback;
    if (__builtin_mul_overflow(count, static_cast<uint64_t>(d), &count)) return kPastAnyFileBytes;
  }
  return __builtin_mul_overflow(count, static_cast<uint64_t>(bitpix / 8), &count) ? kPastAnyFileBytes
                                                                                  : std::min(count, kPastAnyFileBytes);
}
}  // namespace

void check_data_complete(const fs::path& path, const std::string& ext, uint64_t expected) {
  if (ext == ".nii") {
    std::ifstream is(path, std::ios::binary);
    std::string header(352, '\0');
    is.read(header.data(), 352);
    header.resize(static_cast<size_t>(is.gcount()));
    const uint64_t size = fs::file_size(path);
    const uint64_t need = nifti_offset(header) + nifti_data_bytes(header, expected);
    if (size < need) truncated(path, std::to_string(size) + " bytes, header needs " + std::to_string(need));
  } else if (ext == ".nii.gz") {
    // Fast path, reading 64 KB and 4 bytes: a complete single-member gzip file ends with the
    // uncompressed size mod 2^32; a truncated one ends in compressed data that matches it with
    // probability 2^-32. Otherwise (several members, or truncated) inflate it all.
    {
      std::ifstream is(path, std::ios::binary | std::ios::ate);
      const std::streamoff size = is.tellg();
      if (size > 18) {
        std::string head(static_cast<size_t>(std::min<std::streamoff>(size, 1 << 16)), '\0');
        is.seekg(0);
        is.read(head.data(), static_cast<std::streamsize>(head.size()));
        uint32_t isize = 0;
        is.seekg(size - 4);
        is.read(reinterpret_cast<char*>(&isize), 4);
        const std::string header = inflate_prefix(head, 352);
        expected = nifti_data_bytes(header, expected);
        const uint64_t total = nifti_offset(header) + expected;
        if (is && isize == static_cast<uint32_t>(total)) return;
      }
    }
    const std::string bytes = read_all(path);
    bool complete = false;
    const uint64_t n = inflated_size(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), complete);
    if (!complete) truncated(path, "gzip stream ends early");
    if (n < 348 + expected)
      truncated(path, std::to_string(n) + " bytes uncompressed, header needs " + std::to_string(348 + expected));
  } else if (ext == ".nrrd" || ext == ".mha") {
    const std::string bytes = read_all(path);
    size_t data_at = std::string::npos;
    bool compressed = false, detached = false;
    if (ext == ".nrrd") {
      const size_t end = bytes.find("\n\n");
      if (end == std::string::npos) truncated(path, "no end of header");
      const std::string header = bytes.substr(0, end);
      data_at = end + 2;
      compressed =
          header.find("encoding: gz") != std::string::npos || header.find("encoding: gzip") != std::string::npos;
      detached = header.find("data file:") != std::string::npos || header.find("datafile:") != std::string::npos;
      if (!compressed && header.find("encoding: raw") == std::string::npos) detached = true;  // ascii/hex: ITK checks
    } else {
      const size_t key = bytes.find("ElementDataFile");
      if (key == std::string::npos) truncated(path, "no ElementDataFile in header");
      const size_t eol = bytes.find('\n', key);
      if (eol == std::string::npos) truncated(path, "header ends early");
      detached = bytes.substr(key, eol - key).find("LOCAL") == std::string::npos;
      compressed = bytes.substr(0, key).find("CompressedData = True") != std::string::npos;
      data_at = eol + 1;
    }
    if (detached) return;
    if (!compressed) {
      if (bytes.size() - data_at < expected)
        truncated(path,
                  std::to_string(bytes.size() - data_at) + " data bytes, header needs " + std::to_string(expected));
      return;
    }
    bool complete = false;
    const uint64_t n =
        inflated_size(reinterpret_cast<const unsigned char*>(bytes.data() + data_at), bytes.size() - data_at, complete);
    if (!complete || n < expected) truncated(path, "compressed data ends early");
  }
}

namespace {

/// The first 352 bytes of a NIfTI-1 file (gzip or not) and whether they are byte-swapped; false
/// when the file is shorter or not NIfTI-1.
bool nifti_header(gzFile f, std::string& header, bool& swap) {
  header.assign(352, '\0');
  if (gzread(f, header.data(), 352) != 352) return false;
  int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, header.data(), 4);
  swap = sizeof_hdr != 348;
  return !swap || __builtin_bswap32(static_cast<uint32_t>(sizeof_hdr)) == 348;
}

}  // namespace

std::string nifti_spacing_problem(const fs::path& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return {};
  std::string header;
  bool swap = false;
  const bool ok = nifti_header(f, header, swap);
  gzclose(f);
  if (!ok) return {};
  for (int a = 1; a <= 3; ++a) {
    uint32_t u;
    std::memcpy(&u, header.data() + 76 + 4 * static_cast<size_t>(a), 4);
    const float d = std::bit_cast<float>(swap ? __builtin_bswap32(u) : u);
    if (!std::isfinite(d) || !(d > 0)) {
      char b[128];
      std::snprintf(b, sizeof b, "voxel spacing along axis %d is %g mm (pixdim[%d]): it must be a positive number", a,
                    d, a);
      return b;
    }
  }
  return {};
}

bool nifti_has_nonfinite(const fs::path& path) {
  gzFile f = gzopen(path.c_str(), "rb");  // reads uncompressed files as they are
  if (!f) return false;
  const auto close = [&] { gzclose(f); };
  std::string header;
  bool swap = false;
  if (!nifti_header(f, header, swap)) return close(), false;
  uint16_t type;
  std::memcpy(&type, header.data() + 70, 2);
  if (swap) type = __builtin_bswap16(type);
  const size_t width = type == 16 ? 4 : (type == 64 ? 8 : 0);  // NIFTI_TYPE_FLOAT32, FLOAT64
  if (width == 0) return close(), false;
  const uint64_t offset = nifti_offset(header);
  if (offset > 352 && gzseek(f, static_cast<z_off_t>(offset), SEEK_SET) < 0) return close(), false;
  std::vector<unsigned char> buf(1 << 20);
  size_t have = 0;  // bytes in buf, a partial value at its end kept for the next read
  bool bad = false;
  for (int n; !bad && (n = gzread(f, buf.data() + have, static_cast<unsigned>(buf.size() - have))) > 0;) {
    have += static_cast<size_t>(n);
    const size_t whole = have - have % width;
    for (size_t at = 0; at < whole && !bad; at += width) {
      if (width == 4) {
        uint32_t u;
        std::memcpy(&u, buf.data() + at, 4);
        if (swap) u = __builtin_bswap32(u);
        bad = !std::isfinite(std::bit_cast<float>(u));
      } else {
        uint64_t u;
        std::memcpy(&u, buf.data() + at, 8);
        if (swap) u = __builtin_bswap64(u);
        bad = !std::isfinite(std::bit_cast<double>(u));
      }
    }
    std::memmove(buf.data(), buf.data() + whole, have - whole);
    have -= whole;
  }
  close();
  return bad;
}

}  // namespace heartmesh
