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

/// What is wrong with a NIfTI-1 header's voxel spacing (pixdim[1..3] not finite or not
/// positive), read from the file's own bytes: ITK replaces a zero spacing with 1 and passes a
/// negative one on. Empty when nothing is, or the file is not NIfTI-1.
std::string nifti_spacing_problem(const std::filesystem::path& path);

/// Whether a NIfTI-1 file (.nii or .nii.gz) of float32 or float64 voxels holds a NaN or an
/// infinite value, read from its own bytes: ITK 5's NIfTI reader (its vendored nifti_read_buffer)
/// replaces every non-finite voxel with 0 without a word, so the reader cannot tell. False for
/// any other data type or header.
bool nifti_has_nonfinite(const std::filesystem::path& path);

}  // namespace heartmesh
