// ITK's readers accept some truncated files silently (an uncompressed NIfTI cut short, a gzip
// stream without its end). Before trusting a file, check that it holds all the bytes its header
// promises: for raw data by size, for compressed data by inflating the stream to its end.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace heartmesh {

/// Throws IoError when the voxel data of `path` (extension `ext`, e.g. ".nii.gz") is shorter than
/// `expected_bytes` or its compressed stream is cut off. Detached data files are not checked.
void check_data_complete(const std::filesystem::path& path, const std::string& ext, uint64_t expected_bytes);

}  // namespace heartmesh
