// Volume reading and writing through ITK's ImageIO factories (NIfTI, NRRD, MetaImage, DICOM).
#include <gdcmTrace.h>
#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <type_traits>

#include <fcntl.h>
#include <unistd.h>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/volume.h"
#include "io/completeness.h"
#include "io/itk_convert.h"
#include "io/rawiv.h"
#include "io/slice_stack.h"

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

/// Silences std::cerr while it lives: MetaIO (under ITK's .mha/.mhd reader) prints its parse
/// errors there, which would add lines to our one-line error.
class QuietCerr {
 public:
  QuietCerr() : old_(std::cerr.rdbuf(nullptr)) {}
  ~QuietCerr() {
    std::cerr.rdbuf(old_);
    std::cerr.clear();
  }
  QuietCerr(const QuietCerr&) = delete;
  QuietCerr& operator=(const QuietCerr&) = delete;

 private:
  std::streambuf* old_;
};

/// Silences the process's stderr (file descriptor 2) while alive: niftilib prints its own write
/// errors there ("** ERROR: NWAD: wrote only ..."), which the IoError thrown after it replaces.
/// Concurrent and nested holders share one redirection.
class QuietStderr {
 public:
  QuietStderr() {
    const std::lock_guard<std::mutex> g(mutex());
    if (depth()++ > 0) return;
    std::fflush(stderr);
    saved() = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (null >= 0) {
      ::dup2(null, 2);
      ::close(null);
    }
  }
  ~QuietStderr() {
    const std::lock_guard<std::mutex> g(mutex());
    if (--depth() > 0 || saved() < 0) return;
    std::fflush(stderr);
    ::dup2(saved(), 2);
    ::close(saved());
    saved() = -1;
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static int& depth() {
    static int d = 0;
    return d;
  }
  static int& saved() {
    static int fd = -1;
    return fd;
  }
};

/// Held while ITK reads a header or a volume. ITK 5.2's NIfTI reader keeps a static string that
/// ReadImageInformation assigns (two reads at once race on it: ThreadSanitizer found it when the
/// offset stage's two NIfTI files were read back beside each other), and QuietCerr swaps the
/// process's std::cerr, which two at once would leave silenced. Reads are a small part of a
/// run; writes, where the time goes (deflate), stay concurrent.
std::mutex& itk_read_mutex() {
  static std::mutex m;
  return m;
}

/// Checks a file before ITK sees it: exists, known extension, plausible size. Returns the ImageIO.
itk::ImageIOBase::Pointer open_io(const fs::path& path) {
  const std::string ext = full_extension(path);
  if (!kReadable.count(ext))
    throw IoError("unknown volume format '" + ext + "' for " + path.string() +
                  " (expected .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd or a DICOM directory)");
  if (fs::file_size(path) == 0) throw IoError("empty file: " + path.string());
  const std::lock_guard<std::mutex> lock(itk_read_mutex());
  const QuietCerr quiet;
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

/// "a\\b\\c" (a DICOM multi-valued decimal string) as numbers.
std::vector<double> decimals(const itk::MetaDataDictionary& d, const std::string& tag) {
  std::string text;
  std::vector<double> out;
  if (!itk::ExposeMetaData<std::string>(d, tag, text)) return out;
  std::replace(text.begin(), text.end(), '\\', ' ');
  std::istringstream is(text);
  for (double x; is >> x;) out.push_back(x);
  return out;
}

/// The series' slice geometry from each file's image position and orientation.
io_detail::SliceStack slice_stack(const itk::ImageSeriesReader<itk::Image<float, 3>>& reader, const std::string& what) {
  io_detail::SliceStack s;
  const auto* dicts = reader.GetMetaDataDictionaryArray();
  const auto* img = reader.GetOutput();
  s.nx = static_cast<int64_t>(img->GetLargestPossibleRegion().GetSize()[0]);
  s.ny = static_cast<int64_t>(img->GetLargestPossibleRegion().GetSize()[1]);
  s.row_mm = img->GetSpacing()[0];
  s.col_mm = img->GetSpacing()[1];
  std::vector<double> first_iop;
  for (const auto* d : *dicts) {
    const std::vector<double> ipp = decimals(*d, "0020|0032"), iop = decimals(*d, "0020|0037");
    if (ipp.size() != 3 || iop.size() != 6)
      throw InvalidInput(what + " has a slice without image position or orientation");
    if (first_iop.empty()) first_iop = iop;
    for (size_t c = 0; c < 6; ++c)
      if (std::abs(iop[c] - first_iop[c]) > 1e-4)
        throw InvalidInput(what + " holds slices of different orientations: export one volume");
    s.positions.push_back({ipp[0], ipp[1], ipp[2]});
  }
  s.row = normalized(Vec3{first_iop[0], first_iop[1], first_iop[2]});
  s.col = normalized(Vec3{first_iop[3], first_iop[4], first_iop[5]});
  return s;
}

template <class T>
Image<T> read_dicom_dir(const fs::path& dir, std::vector<std::string>* notes) {
  using ItkT = itk::Image<float, 3>;
  // GDCM's own messages (a position that is not unique, ...) would add lines to ours below.
  gdcm::Trace::ErrorOff();
  gdcm::Trace::WarningOff();
  // ITK's "No Series were found" warning, likewise (restored after the lookup).
  const bool itk_warnings = itk::Object::GetGlobalWarningDisplay();
  itk::Object::SetGlobalWarningDisplay(false);
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(true);
  names->SetDirectory(dir.string());
  const auto uids = names->GetSeriesUIDs();
  itk::Object::SetGlobalWarningDisplay(itk_warnings);
  if (uids.empty()) throw IoError("no DICOM series in directory " + dir.string());
  if (uids.size() > 1)
    throw InvalidInput("directory " + dir.string() + " holds " + std::to_string(uids.size()) +
                       " DICOM series; point to a directory with one");
  // GDCMSeriesFileNames orders the files by image position along the slice normal.
  const auto files = names->GetFileNames(uids.front());
  const std::string what = "DICOM series in " + dir.string();
  if (files.size() < 2) throw InvalidInput("not a 3-D volume: " + what + " has one slice");
  auto reader = itk::ImageSeriesReader<ItkT>::New();
  reader->SetImageIO(itk::GDCMImageIO::New());
  reader->SetFileNames(files);
  reader->GlobalWarningDisplayOff();  // uneven slices are reported below, in one line
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot read " + what + ": " + one_line(e));
  }
  const io_detail::SliceStack stack = slice_stack(*reader, what);
  const io_detail::StackPlan plan = io_detail::plan_stack(stack, what);
  if (plan.regular) return itkconv::from_itk<T, float>(reader->GetOutput());
  if constexpr (std::is_same_v<T, float>) {
    const float* px = reader->GetOutput()->GetBufferPointer();
    const size_t count = reader->GetOutput()->GetLargestPossibleRegion().GetNumberOfPixels();
    const float lowest = count ? *std::min_element(px, px + count) : 0.f;
    if (notes) notes->push_back(plan.note);
    return io_detail::resample_stack(stack, plan, px, lowest);
  } else {
    throw InvalidInput(what + ": a label map must be evenly spaced without tilt (" + plan.note + ")");
  }
}

/// Refuses a header whose grid could not be held in this machine's memory, before anything is
/// allocated (the file's own voxels and ours, `voxel_bytes` each), naming the memory it needs;
/// sizes that overflow 64 bits are refused too.
void check_memory(const itk::ImageIOBase* io, const fs::path& path, size_t voxel_bytes) {
  uint64_t voxels = 1;
  std::string dims;
  for (unsigned a = 0; a < io->GetNumberOfDimensions(); ++a) {
    dims += (a ? " x " : "") + std::to_string(io->GetDimensions(a));
    if (__builtin_mul_overflow(voxels, static_cast<uint64_t>(io->GetDimensions(a)), &voxels))
      throw InvalidInput("cannot read " + path.string() + ": a grid of " + dims + "... voxels overflows 64 bits");
  }
  const double need = static_cast<double>(voxels) *
                      static_cast<double>(io->GetComponentSize() * io->GetNumberOfComponents() + voxel_bytes);
  const double have = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  if (need > have) {
    char b[160];
    std::snprintf(b, sizeof b,
                  ": its header claims %s voxels, which need %.1f GB to read, more than this machine's %.1f GB",
                  dims.c_str(), need / 1e9, have / 1e9);
    throw ResourceError("cannot read " + path.string() + b);
  }
}

/// Refuses voxel spacings that are not finite and positive (from a NIfTI header's own bytes:
/// ITK replaces 0 with 1) or not a scan's, as the ImageIO reads them.
void check_spacing(const itk::ImageIOBase* io, const fs::path& path) {
  const std::string ext = full_extension(path);
  if (ext == ".nii" || ext == ".nii.gz")
    if (const std::string why = nifti_spacing_problem(path); !why.empty())
      throw InvalidInput("cannot read " + path.string() + ": " + why);
  // A CT's voxels: from a micro-CT's micrometre to a few cm; beyond that the header is wrong.
  constexpr double kMinMm = 1e-3, kMaxMm = 100;
  for (unsigned a = 0; a < 3; ++a)
    if (const double d = io->GetSpacing(a); !std::isfinite(d) || !(d >= kMinMm && d <= kMaxMm)) {
      char b[160];
      std::snprintf(b, sizeof b, ": voxel spacing along axis %u is %g mm, not a scan's (%g-%g mm)", a + 1, d, kMinMm,
                    kMaxMm);
      throw InvalidInput("cannot read " + path.string() + b);
    }
}

template <class T>
Image<T> read_any(const fs::path& path, std::vector<std::string>* notes = nullptr) {
  if (!fs::exists(path)) throw IoError("file not found: " + path.string());
  if (fs::is_directory(path)) return read_dicom_dir<T>(path, notes);
  if (full_extension(path) == ".rawiv") {
    Volume f = read_rawiv(path);
    Image<T> out(f.grid);
    std::transform(f.data.begin(), f.data.end(), out.data.begin(), [](float x) { return static_cast<T>(x); });
    return out;
  }
  auto io = open_io(path);
  check_3d(io.GetPointer(), path);
  check_memory(io.GetPointer(), path, sizeof(T));
  check_data_complete(path, full_extension(path), io->GetImageSizeInBytes());
  check_spacing(io.GetPointer(), path);
  // ITK 5's NIfTI reader turns NaN and infinite voxels into 0 unseen (completeness.h), so a
  // NIfTI file of floating-point voxels is checked from its own bytes.
  if (const std::string ext = full_extension(path); (ext == ".nii" || ext == ".nii.gz") &&
                                                    (io->GetComponentType() == itk::IOComponentEnum::FLOAT ||
                                                     io->GetComponentType() == itk::IOComponentEnum::DOUBLE) &&
                                                    nifti_has_nonfinite(path))
    throw InvalidInput("volume " + path.string() + " contains NaN or infinite values");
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
    const std::lock_guard<std::mutex> lock(itk_read_mutex());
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
      const QuietStderr quiet;
      writer->Update();
    } catch (const itk::ExceptionObject& e) {
      throw IoError("cannot write " + path.string() + ": " + one_line(e));
    }
    // ITK's NIfTI writer can fail to write the data (a full disk) without throwing: the file
    // is read back to its end before it takes its final name.
    if (ext != ".nii" && ext != ".nii.gz") return;  // the other writers report their failures
    try {
      const auto io = open_io(tmp);
      check_data_complete(tmp, ext, io->GetImageSizeInBytes());
    } catch (const IoError&) {
      throw IoError("cannot write " + path.string());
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

Volume read_volume(const fs::path& path, std::vector<std::string>* notes) { return read_any<float>(path, notes); }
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
