// VTK XML files (.vtu, .vtp) with every array in one appended block, each array compressed in
// zlib blocks (VTK's vtkZLibDataCompressor layout, UInt64 headers): what ParaView, VTK, meshio and
// svMultiPhysics read. The one writer of heartmesh's .vtu and .vtp files, and their reader.
//
// Compression: libdeflate at level 1, in blocks of kBlockBytes compressed side by side. On the
// real CT's blood mesh (docs/performance.md "Output formats") it writes a quarter of the raw bytes
// at about 400 MB/s per core, 2.7 times zlib's level 1 (which writes 4 % more).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <vector>

namespace heartmesh::vtkxml {

inline constexpr size_t kBlockBytes = size_t{1} << 20;

/// The bytes of a vector of trivially copyable values.
template <class T>
std::span<const std::byte> bytes_of(const std::vector<T>& v) {
  return std::as_bytes(std::span<const T>(v));
}

/// A cell array's "offsets": every cell of `per_cell` points, so cell i ends at per_cell * (i + 1).
std::vector<int64_t> uniform_offsets(size_t cells, int64_t per_cell);

/// A file's arrays, compressed as they are added, then written after its XML.
class AppendedArrays {
 public:
  /// Compresses `data` (little-endian values of `type`: Float64, Float32, Int64, Int32, UInt8)
  /// and returns the DataArray element that refers to it. An empty name: none (the points).
  std::string add(const char* type, const std::string& name, int components, std::span<const std::byte> data);
  /// Writes xml (which must hold the elements add returned), then the appended data and the
  /// file's closing tags.
  void write(std::ostream& os, const std::string& xml) const;

 private:
  std::vector<char> data_;  // each array: its block header, then its compressed blocks
};

/// <?xml ...?> and the VTKFile element of a file of `type` (UnstructuredGrid, PolyData) whose
/// arrays AppendedArrays compressed.
std::string file_open(const char* type);

/// A file written by AppendedArrays, read back: the XML up to its appended data, then the arrays.
class Reader {
 public:
  /// IoError naming the file when it is not one (not VTK XML, not compressed appended data).
  explicit Reader(const std::filesystem::path& path);
  const std::string& xml() const { return xml_; }
  /// The array at `offset` (from its DataArray element), uncompressed; `expect` bytes when given
  /// (an array of another size is refused). IoError for any block that does not fit the file.
  std::vector<std::byte> array(uint64_t offset, std::optional<uint64_t> expect = std::nullopt);
  /// The array of the DataArray element whose Name is `name` (or, with an empty name, the first
  /// unnamed one), uncompressed (`expect` bytes when given); IoError when there is none. Its type
  /// and components are returned.
  std::vector<std::byte> named(const std::string& name, std::string* type = nullptr, int* components = nullptr,
                               std::optional<uint64_t> expect = std::nullopt);
  /// The unsigned number after `key` (for example `NumberOfPoints="`) in the XML.
  uint64_t count(const char* key) const;

 private:
  std::filesystem::path path_;
  std::ifstream is_;
  std::string xml_;
  std::streamoff start_ = 0;  // the first byte after '_'
  uint64_t file_bytes_ = 0;
};

}  // namespace heartmesh::vtkxml
