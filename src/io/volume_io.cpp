// Volume reading and writing through ITK's ImageIO factories (NIfTI, NRRD, MetaImage, DICOM).
#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/volume.h"
#include "io/completeness.h"
#include "io/itk_convert.h"
#include "io/rawiv.h"

namespace heartmesh {
namespace fs = std::filesystem;

Vec3 Grid::to_physical(const Vec3& ijk) const {
  return origin + direction * Vec3{ijk.x * spacing.x, ijk.y * spacing.y, ijk.z * spacing.z};
}
Vec3 Grid::to_index(const Vec3& p) const {
  const Vec3 q = inverse(direction) * (p - origin);
  return {q.x / spacing.x, q.y / spacing.y, q.z / spacing.z};
}
Mat3 Grid::index_to_physical() const {
  Mat3 s;
  s(0, 0) = spacing.x;
  s(1, 1) = spacing.y;
  s(2, 2) = spacing.z;
  return direction * s;
}
bool Grid::same_geometry(const Grid& o, double tol) const {
  if (size != o.size) return false;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(spacing[a] - o.spacing[a]) > tol || std::abs(origin[a] - o.origin[a]) > tol * 100) return false;
  }
  for (int i = 0; i < 9; ++i)
    if (std::abs(direction.m[static_cast<size_t>(i)] - o.direction.m[static_cast<size_t>(i)]) > tol) return false;
  return true;
}

std::pair<float, float> value_range(const Volume& v) {
  if (v.data.empty()) return {0.f, 0.f};
  constexpr long kBlock = 1 << 20;  // fixed blocks; min and max are exact in any order
  const long blocks = (static_cast<long>(v.data.size()) + kBlock - 1) / kBlock;
  std::vector<std::pair<float, float>> part(static_cast<size_t>(blocks));
  parallel_for(blocks, 1, [&](long b0, long b1) {
    for (long b = b0; b < b1; ++b) {
      const auto first = v.data.begin() + b * kBlock,
                 last = v.data.begin() + std::min<long>(static_cast<long>(v.data.size()), (b + 1) * kBlock);
      const auto [lo, hi] = std::minmax_element(first, last);
      part[static_cast<size_t>(b)] = {*lo, *hi};
    }
  });
  std::pair<float, float> r = part[0];
  for (const auto& [lo, hi] : part) r = {std::min(r.first, lo), std::max(r.second, hi)};
  return r;
}

namespace {

const std::set<std::string> kReadable = {".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd"};
const std::set<std::string> kWritable = {".nii", ".nii.gz", ".nrrd", ".mha", ".mhd"};

std::string one_line(const itk::ExceptionObject& e) {
  std::string s = e.GetDescription();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

/// Checks a file before ITK sees it: exists, known extension, plausible size. Returns the ImageIO.
itk::ImageIOBase::Pointer open_io(const fs::path& path) {
  const std::string ext = full_extension(path);
  if (!kReadable.count(ext))
    throw IoError("unknown volume format '" + ext + "' for " + path.string() +
                  " (expected .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd or a DICOM directory)");
  if (fs::file_size(path) == 0) throw IoError("empty file: " + path.string());
  auto io = itk::ImageIOFactory::CreateImageIO(path.c_str(), itk::ImageIOFactory::IOFileModeEnum::ReadMode);
  if (!io) throw IoError("cannot read " + path.string() + ": not a valid " + ext + " file (corrupt header)");
  try {
    io->SetFileName(path.string());
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot read " + path.string() + ": corrupt header (" + one_line(e) + ")");
  }
  return io;
}

void check_3d(const itk::ImageIOBase* io, const fs::path& path) {
  const unsigned n = io->GetNumberOfDimensions();
  unsigned real_dims = 0;
  for (unsigned a = 0; a < n; ++a)
    if (io->GetDimensions(a) > 1) ++real_dims;
  if (n < 3 || real_dims < 3)
    throw InvalidInput("not a 3-D volume: " + path.string() + " has " + std::to_string(real_dims) +
                       " dimension(s) with more than one voxel");
  if (n > 3 && io->GetDimensions(3) > 1) throw InvalidInput("not a 3-D volume: " + path.string() + " is 4-D");
  if (io->GetNumberOfComponents() != 1)
    throw InvalidInput("not a scalar volume: " + path.string() + " has " + std::to_string(io->GetNumberOfComponents()) +
                       " components per voxel");
}

template <class T>
Image<T> read_dicom_dir(const fs::path& dir) {
  using ItkT = itk::Image<float, 3>;
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(true);
  names->SetDirectory(dir.string());
  const auto& uids = names->GetSeriesUIDs();
  if (uids.empty()) throw IoError("no DICOM series in directory " + dir.string());
  if (uids.size() > 1)
    throw InvalidInput("directory " + dir.string() + " holds " + std::to_string(uids.size()) +
                       " DICOM series; point to a directory with one");
  // GDCMSeriesFileNames orders the files by image position along the slice normal.
  const auto files = names->GetFileNames(uids.front());
  if (files.size() < 2) throw InvalidInput("not a 3-D volume: DICOM series in " + dir.string() + " has one slice");
  auto reader = itk::ImageSeriesReader<ItkT>::New();
  reader->SetImageIO(itk::GDCMImageIO::New());
  reader->SetFileNames(files);
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot read DICOM series in " + dir.string() + ": " + one_line(e));
  }
  return itkconv::from_itk<T, float>(reader->GetOutput());
}

template <class T>
Image<T> read_any(const fs::path& path) {
  if (!fs::exists(path)) throw IoError("file not found: " + path.string());
  if (fs::is_directory(path)) return read_dicom_dir<T>(path);
  if (full_extension(path) == ".rawiv") {
    Volume f = read_rawiv(path);
    Image<T> out(f.grid);
    std::transform(f.data.begin(), f.data.end(), out.data.begin(), [](float x) { return static_cast<T>(x); });
    return out;
  }
  auto io = open_io(path);
  check_3d(io.GetPointer(), path);
  check_data_complete(path, full_extension(path), io->GetImageSizeInBytes());
  // The ImageIO reads the file's own pixel type into one buffer, converted in parallel into
  // ours: no intermediate ITK image (ImageFileReader allocates one and converts serially, which
  // doubled the memory touched while reading a CT).
  Image<T> v;
  bool done = false;
  const auto read_as = [&]<class U>(U) {
    std::vector<U> buf(static_cast<size_t>(io->GetImageSizeInBytes() / sizeof(U)));
    itk::ImageIORegion region(3);
    for (unsigned a = 0; a < 3; ++a) {
      region.SetIndex(a, 0);
      region.SetSize(a, io->GetDimensions(a));
    }
    io->SetIORegion(region);
    try {
      io->Read(buf.data());
    } catch (const itk::ExceptionObject& e) {
      throw IoError("cannot read " + path.string() + ": truncated or corrupt data (" + one_line(e) + ")");
    }
    Grid g;
    for (unsigned a = 0; a < 3; ++a) {
      g.size[a] = static_cast<int64_t>(io->GetDimensions(a));
      g.spacing[static_cast<int>(a)] = io->GetSpacing(a);
      g.origin[static_cast<int>(a)] = io->GetOrigin(a);
      const std::vector<double> d = io->GetDirection(a);  // axis a's direction: column a
      for (unsigned r = 0; r < 3; ++r)
        g.direction(static_cast<int>(r), static_cast<int>(a)) = r < d.size() ? d[r] : (r == a ? 1.0 : 0.0);
    }
    if (buf.size() != static_cast<size_t>(g.voxel_count()))
      throw IoError("cannot read " + path.string() + ": data size does not match the header");
    v.grid = g;
    v.data.resize(buf.size());
    std::atomic<bool> finite{true};
    parallel_for(static_cast<long>(buf.size()), 1 << 16, [&](long b, long e) {
      bool ok = true;
      for (long i = b; i < e; ++i) {
        const U x = buf[static_cast<size_t>(i)];
        if constexpr (std::is_floating_point_v<U>) ok = ok && std::isfinite(x);
        v.data[static_cast<size_t>(i)] = static_cast<T>(x);
      }
      if (!ok) finite = false;
    });
    if (!finite) throw InvalidInput("volume " + path.string() + " contains NaN or infinite values");
    done = true;
  };
  using C = itk::IOComponentEnum;
  switch (io->GetComponentType()) {
    case C::UCHAR:
      read_as(uint8_t{});
      break;
    case C::CHAR:
      read_as(int8_t{});
      break;
    case C::USHORT:
      read_as(uint16_t{});
      break;
    case C::SHORT:
      read_as(int16_t{});
      break;
    case C::UINT:
      read_as(uint32_t{});
      break;
    case C::INT:
      read_as(int32_t{});
      break;
    case C::FLOAT:
      read_as(float{});
      break;
    case C::DOUBLE:
      read_as(double{});
      break;
    default:
      break;
  }
  if (done) return v;
  using Pixel = std::conditional_t<std::is_same_v<T, float>, float, int16_t>;
  using ItkT = itk::Image<Pixel, 3>;
  auto reader = itk::ImageFileReader<ItkT>::New();
  reader->SetFileName(path.string());
  reader->SetImageIO(io);
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot read " + path.string() + ": truncated or corrupt data (" + one_line(e) + ")");
  }
  v = itkconv::from_itk<T, Pixel>(reader->GetOutput());
  for (auto x : v.data)
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(x)) throw InvalidInput("volume " + path.string() + " contains NaN or infinite values");
    }
  return v;
}

template <class T>
void write_any(const Image<T>& v, const fs::path& path) {
  const std::string ext = full_extension(path);
  if (ext == ".rawiv") {
    if constexpr (std::is_same_v<T, float>) {
      write_atomically(path, [&](const fs::path& tmp) { write_rawiv(v, tmp); });
    } else {
      Volume f(v.grid);
      std::transform(v.data.begin(), v.data.end(), f.data.begin(), [](T x) { return static_cast<float>(x); });
      write_atomically(path, [&](const fs::path& tmp) { write_rawiv(f, tmp); });
    }
    return;
  }
  if (!kWritable.count(ext))
    throw IoError("cannot write volume format '" + ext + "' (" + path.string() +
                  "); use .nii.gz, .nii, .nrrd, .mha or .rawiv");
  if (v.grid.voxel_count() <= 0 || static_cast<int64_t>(v.data.size()) != v.grid.voxel_count())
    throw InvalidInput("cannot write an empty volume to " + path.string());
  auto img = itkconv::to_itk(v);
  const auto write_to = [&](const fs::path& tmp) {
    auto writer = itk::ImageFileWriter<itkconv::ItkImage<T>>::New();
    writer->SetFileName(tmp.string());
    writer->SetInput(img);
    writer->SetUseCompression(ext != ".nii" && ext != ".mhd");
    try {
      writer->Update();
    } catch (const itk::ExceptionObject& e) {
      throw IoError("cannot write " + path.string() + ": " + one_line(e));
    }
  };
  if (ext != ".mhd") {
    write_atomically(path, write_to);
    return;
  }
  // A .mhd header names its .raw data file, so it cannot be renamed after writing: write the data
  // file first under its final name, the header last, and remove both on failure.
  const fs::path raw = fs::path(path).replace_extension(".raw");
  try {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    write_to(path);
  } catch (...) {
    std::error_code ec;
    fs::remove(path, ec);
    fs::remove(raw, ec);
    throw;
  }
}

}  // namespace

Volume read_volume(const fs::path& path) { return read_any<float>(path); }
LabelMap read_label_map(const fs::path& path) { return read_any<int16_t>(path); }
void write_volume(const Volume& v, const fs::path& path) { write_any(v, path); }
void write_label_map(const LabelMap& v, const fs::path& path) { write_any(v, path); }
void write_ct_int16(const Volume& v, const fs::path& path) {
  if (full_extension(path) == ".rawiv") return write_any(v, path);
  Image<int16_t> q(v.grid);
  parallel_for(static_cast<long>(v.data.size()), 1 << 16, [&](long b, long e) {
    for (long i = b; i < e; ++i)
      q.data[static_cast<size_t>(i)] =
          static_cast<int16_t>(std::clamp(std::lround(v.data[static_cast<size_t>(i)]), -32768L, 32767L));
  });
  write_any(q, path);
}

}  // namespace heartmesh
