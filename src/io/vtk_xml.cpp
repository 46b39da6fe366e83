#include "io/vtk_xml.h"

#include <libdeflate.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <memory>
#include <optional>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"

namespace heartmesh::vtkxml {
namespace fs = std::filesystem;
namespace {

static_assert(std::endian::native == std::endian::little, "the VTK XML files declare LittleEndian");

struct CompressorFree {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};
struct DecompressorFree {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

void put_u64(std::vector<char>& out, uint64_t x) {
  const char* c = reinterpret_cast<const char*>(&x);
  out.insert(out.end(), c, c + 8);
}

/// The unsigned number at `at` in `s`; nullopt when there is none or it overflows.
std::optional<uint64_t> number_at(const std::string& s, size_t at) {
  if (at >= s.size()) return std::nullopt;
  uint64_t x = 0;
  const auto [end, ec] = std::from_chars(s.data() + at, s.data() + s.size(), x);
  if (ec != std::errc() || end == s.data() + at) return std::nullopt;
  return x;
}

/// The value of attribute `key` in the element `e` ("" when absent).
std::string attribute(const std::string& e, const std::string& key) {
  const size_t at = e.find(" " + key + "=\"");
  if (at == std::string::npos) return {};
  const size_t from = at + key.size() + 3, to = e.find('"', from);
  return to == std::string::npos ? std::string() : e.substr(from, to - from);
}

}  // namespace

std::string file_open(const char* type) {
  return std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"") + type +
         "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\" "
         "compressor=\"vtkZLibDataCompressor\">\n";
}

std::vector<int64_t> uniform_offsets(size_t cells, int64_t per_cell) {
  std::vector<int64_t> o(cells);
  for (size_t i = 0; i < cells; ++i) o[i] = per_cell * static_cast<int64_t>(i + 1);
  return o;
}

std::string AppendedArrays::add(const char* type, const std::string& name, int components,
                                std::span<const std::byte> data) {
  const uint64_t offset = data_.size();
  const size_t blocks = data.empty() ? 0 : (data.size() + kBlockBytes - 1) / kBlockBytes;
  // Each block compressed on its own (the same bytes whatever the thread count), then joined.
  std::vector<std::vector<char>> packed(blocks);
  parallel_for(static_cast<long>(blocks), 1, [&](long b, long e) {
    std::unique_ptr<libdeflate_compressor, CompressorFree> c(libdeflate_alloc_compressor(1));
    if (!c) throw std::bad_alloc();
    for (long i = b; i < e; ++i) {
      const size_t from = static_cast<size_t>(i) * kBlockBytes, n = std::min(kBlockBytes, data.size() - from);
      auto& out = packed[static_cast<size_t>(i)];
      out.resize(libdeflate_zlib_compress_bound(c.get(), n));
      out.resize(libdeflate_zlib_compress(c.get(), data.data() + from, n, out.data(), out.size()));
    }
  });
  // VTK's header: the block count, the block size, the last block's size (0 when full), each
  // block's compressed size.
  put_u64(data_, blocks);
  put_u64(data_, kBlockBytes);
  put_u64(data_, data.size() % kBlockBytes);
  for (const auto& p : packed) put_u64(data_, p.size());
  for (const auto& p : packed) data_.insert(data_.end(), p.begin(), p.end());
  return std::string("<DataArray type=\"") + type + "\"" + (name.empty() ? "" : " Name=\"" + name + "\"") +
         (components > 1 ? " NumberOfComponents=\"" + std::to_string(components) + "\"" : std::string()) +
         " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
}

void AppendedArrays::write(std::ostream& os, const std::string& xml) const {
  const std::string head = xml + "<AppendedData encoding=\"raw\">\n_";
  const std::string tail = "\n</AppendedData>\n</VTKFile>\n";
  os.write(head.data(), static_cast<std::streamsize>(head.size()));
  os.write(data_.data(), static_cast<std::streamsize>(data_.size()));
  os.write(tail.data(), static_cast<std::streamsize>(tail.size()));
}

Reader::Reader(const fs::path& path) : path_(path), is_(path, std::ios::binary) {
  if (!is_) throw IoError("cannot read " + path.string() + ": file not found");
  const std::string not_ours =
      "cannot read " + path.string() + ": not a heartmesh VTK XML file (no compressed appended data)";
  for (std::string line; std::getline(is_, line);) {
    xml_ += line + "\n";
    if (line.find("<AppendedData encoding=\"raw\">") != std::string::npos) break;
    if (xml_.size() > (1 << 16)) throw IoError(not_ours);
  }
  if (is_.get() != '_' || xml_.find("header_type=\"UInt64\"") == std::string::npos ||
      xml_.find("byte_order=\"LittleEndian\"") == std::string::npos ||
      xml_.find("compressor=\"vtkZLibDataCompressor\"") == std::string::npos)
    throw IoError(not_ours);
  start_ = is_.tellg();
  file_bytes_ = fs::file_size(path);
}

uint64_t Reader::count(const char* key) const {
  const size_t at = xml_.find(key);
  const auto n = at == std::string::npos ? std::nullopt : number_at(xml_, at + std::strlen(key));
  if (!n) throw IoError("cannot read " + path_.string() + ": no " + std::string(key) + " count");
  return *n;
}

std::vector<std::byte> Reader::array(uint64_t offset, std::optional<uint64_t> expect) {
  const auto bad = [&](const std::string& why) { return IoError("cannot read " + path_.string() + ": " + why); };
  // Every size is checked against the file before anything is allocated for it.
  if (offset > file_bytes_) throw bad("an array's offset lies beyond the file");
  is_.clear();
  is_.seekg(start_ + static_cast<std::streamoff>(offset));
  const auto u64 = [&] {
    uint64_t x = 0;
    is_.read(reinterpret_cast<char*>(&x), 8);
    if (!is_) throw bad("truncated array header");
    return x;
  };
  const uint64_t blocks = u64(), block = u64(), last = u64();
  if (blocks > file_bytes_ / 8 || block == 0 || block > (uint64_t{1} << 30) || last >= block)
    throw bad("an array's block header does not fit the file");
  const uint64_t bytes = blocks == 0 ? 0 : (blocks - 1) * block + (last ? last : block);
  if (expect && bytes != *expect)
    throw bad("an array of " + std::to_string(bytes) + " bytes where " + std::to_string(*expect) + " were expected");
  std::vector<uint64_t> sizes(blocks);
  uint64_t total = 0;
  for (auto& s : sizes) {
    s = u64();
    if (s > file_bytes_ || (total += s) > file_bytes_) throw bad("an array's blocks do not fit the file");
  }
  // An array as large as 1032 times its compressed size cannot be deflate's output.
  if (bytes / 1032 > total + blocks) throw bad("an array's blocks are too small for its size");
  std::vector<std::byte> out(bytes);
  std::vector<char> in;
  std::unique_ptr<libdeflate_decompressor, DecompressorFree> d(libdeflate_alloc_decompressor());
  if (!d) throw std::bad_alloc();
  for (uint64_t b = 0; b < blocks; ++b) {
    in.resize(sizes[b]);
    is_.read(in.data(), static_cast<std::streamsize>(in.size()));
    if (!is_) throw bad("truncated array");
    const size_t n = b + 1 < blocks || last == 0 ? block : last;
    if (libdeflate_zlib_decompress(d.get(), in.data(), in.size(), out.data() + b * block, n, nullptr) !=
        LIBDEFLATE_SUCCESS)
      throw bad("a compressed block is corrupt");
  }
  return out;
}

std::vector<std::byte> Reader::named(const std::string& name, std::string* type, int* components,
                                     std::optional<uint64_t> expect) {
  for (size_t at = xml_.find("<DataArray "); at != std::string::npos; at = xml_.find("<DataArray ", at + 1)) {
    const std::string e = xml_.substr(at, xml_.find('>', at) - at);
    if (attribute(e, "Name") != name) continue;
    const auto offset = number_at(attribute(e, "offset"), 0);
    if (!offset) break;
    if (type) *type = attribute(e, "type");
    if (components) {
      const std::string k = attribute(e, "NumberOfComponents");
      const auto c = k.empty() ? std::optional<uint64_t>(1) : number_at(k, 0);
      if (!c || *c < 1 || *c > 9)
        throw IoError("cannot read " + path_.string() + ": array '" + name + "' has a bad NumberOfComponents");
      *components = static_cast<int>(*c);
    }
    return array(*offset, expect);
  }
  throw IoError("cannot read " + path_.string() + ": no array '" + name + "'");
}

}  // namespace heartmesh::vtkxml
