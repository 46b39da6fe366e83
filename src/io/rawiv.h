// VolRover's .rawiv volume format (the seed's viewer): a 68-byte big-endian header followed by
// big-endian float32 values, x fastest. The format has no direction cosines: positions are written
// in index space scaled by spacing and shifted by the origin, i.e. exact for axis-aligned grids.
#pragma once

#include <filesystem>

#include "heartmesh/volume.h"

namespace heartmesh {
void write_rawiv(const Volume& v, const std::filesystem::path& path);
Volume read_rawiv(const std::filesystem::path& path);
}  // namespace heartmesh
