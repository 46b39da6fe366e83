// Writing a CT as a DICOM series, one file per slice, with the tags a reader needs to place the
// slices (image position and orientation, pixel spacing, slice thickness, shared series UID).
#include <itkGDCMImageIO.h>
#include <itkImageFileWriter.h>
#include <itkMetaDataObject.h>

#include <cstdio>
#include <sstream>

#include "heartmesh/error.h"
#include "heartmesh/volume.h"

namespace heartmesh {
namespace fs = std::filesystem;

void write_dicom_series(const Volume& v, const fs::path& dir, const std::vector<int>& file_order,
                        const std::vector<Vec3>& positions) {
  const auto& g = v.grid;
  if (fs::exists(dir) && !fs::is_empty(dir)) throw IoError("DICOM output directory is not empty: " + dir.string());
  if (!file_order.empty() && static_cast<int64_t>(file_order.size()) != g.size[2])
    throw InvalidParameter("file_order must have one entry per slice");
  if (!positions.empty() && static_cast<int64_t>(positions.size()) != g.size[2])
    throw InvalidParameter("positions must have one entry per slice");
  fs::create_directories(dir);
  using Slice = itk::Image<int16_t, 3>;
  const std::string study_uid = "1.2.826.0.1.3680043.2.1125.1.7001";
  const std::string series_uid = "1.2.826.0.1.3680043.2.1125.1.7002";
  std::ostringstream iop;
  iop.precision(10);
  iop << g.direction(0, 0) << "\\" << g.direction(1, 0) << "\\" << g.direction(2, 0) << "\\" << g.direction(0, 1)
      << "\\" << g.direction(1, 1) << "\\" << g.direction(2, 1);
  try {
    for (int64_t k = 0; k < g.size[2]; ++k) {
      auto img = Slice::New();
      Slice::RegionType region;
      region.SetSize({static_cast<itk::SizeValueType>(g.size[0]), static_cast<itk::SizeValueType>(g.size[1]), 1});
      img->SetRegions(region);
      Slice::SpacingType sp;
      sp[0] = g.spacing.x;
      sp[1] = g.spacing.y;
      sp[2] = g.spacing.z;
      img->SetSpacing(sp);
      const Vec3 o =
          positions.empty() ? g.to_physical({0, 0, static_cast<double>(k)}) : positions[static_cast<size_t>(k)];
      Slice::PointType origin;
      origin[0] = o.x;
      origin[1] = o.y;
      origin[2] = o.z;
      img->SetOrigin(origin);
      Slice::DirectionType d;
      for (unsigned r = 0; r < 3; ++r)
        for (unsigned c = 0; c < 3; ++c) d(r, c) = g.direction(static_cast<int>(r), static_cast<int>(c));
      img->SetDirection(d);
      img->Allocate();
      int16_t* out = img->GetBufferPointer();
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const float x = std::round(v.at(i, j, k));
          *out++ = static_cast<int16_t>(std::clamp(x, -32768.f, 32767.f));
        }
      auto io = itk::GDCMImageIO::New();
      io->KeepOriginalUIDOn();
      auto& dict = img->GetMetaDataDictionary();
      std::ostringstream ipp;
      ipp.precision(10);
      ipp << o.x << "\\" << o.y << "\\" << o.z;
      const int number = file_order.empty() ? static_cast<int>(k) : file_order[static_cast<size_t>(k)];
      itk::EncapsulateMetaData<std::string>(dict, "0008|0060", "CT");
      itk::EncapsulateMetaData<std::string>(dict, "0008|0016", "1.2.840.10008.5.1.4.1.1.2");
      itk::EncapsulateMetaData<std::string>(dict, "0008|0018", series_uid + "." + std::to_string(k + 1));
      itk::EncapsulateMetaData<std::string>(dict, "0020|000d", study_uid);
      itk::EncapsulateMetaData<std::string>(dict, "0020|000e", series_uid);
      itk::EncapsulateMetaData<std::string>(dict, "0020|0013", std::to_string(number + 1));
      itk::EncapsulateMetaData<std::string>(dict, "0020|0032", ipp.str());
      itk::EncapsulateMetaData<std::string>(dict, "0020|0037", iop.str());
      itk::EncapsulateMetaData<std::string>(dict, "0018|0050", std::to_string(g.spacing.z));
      itk::EncapsulateMetaData<std::string>(dict, "0028|0004", "MONOCHROME2");
      itk::EncapsulateMetaData<std::string>(dict, "0028|1052", "0");
      itk::EncapsulateMetaData<std::string>(dict, "0028|1053", "1");
      auto writer = itk::ImageFileWriter<Slice>::New();
      char name[64];
      std::snprintf(name, sizeof name, "slice_%04d.dcm", number);
      writer->SetFileName((dir / name).string());
      writer->SetInput(img);
      writer->SetImageIO(io);
      writer->UseInputMetaDataDictionaryOff();
      io->SetMetaDataDictionary(dict);
      writer->Update();
    }
  } catch (const itk::ExceptionObject& e) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    throw IoError("cannot write DICOM series to " + dir.string() + ": " + e.GetDescription());
  }
}

}  // namespace heartmesh
