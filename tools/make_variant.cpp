// Writes one scan variant (tools/variants.h) into a directory: ct.nii.gz (int16 HU, as scanners
// write) or, for the DICOM variants, the series in ct/, truth.nii.gz (heartmesh numbering) or, for the real CT, the
// reference masks clipped to the variant's field of view, and variant.json (what it is, what it removed, the Dice it
// must reach, and how to evaluate a model against it).
//   build/heartmesh-variant NAME OUTDIR [--small] [--data ../shared/data]
//   build/heartmesh-variant --list
#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "heartmesh/error.h"
#include "variants.h"

using namespace heartmesh;

int main(int argc, char** argv) {
  CLI::App app{"A scan variant with exact truth, made from ../shared/data"};
  std::string name, out, data = "../shared/data";
  bool small = false, list = false;
  app.add_option("name", name, "the variant (--list shows them)");
  app.add_option("out", out, "output directory");
  app.add_option("--data", data, "the shared data folder");
  app.add_flag("--small", small, "the quick version: the label map at twice its spacing");
  app.add_flag("--list", list, "list the variants");
  CLI11_PARSE(app, argc, argv);
  try {
    if (list) {
      for (const auto& v : variants::all())
        std::printf("%-18s %-14s %s\n", v.name.c_str(), v.kind.c_str(), v.description.c_str());
      return 0;
    }
    if (name.empty() || out.empty()) throw InvalidParameter("give a variant name and an output directory");
    const variants::VariantDef& v = variants::find(name);
    const variants::Scan s = variants::make(v, data, small);
    std::filesystem::create_directories(out);
    const std::filesystem::path dir(out);
    nlohmann::json j = {
        {"name", v.name}, {"kind", v.kind}, {"description", v.description}, {"min_dice", v.min_dice}, {"small", small}};
    if (s.dicom) {
      write_dicom_series(s.dicom->slices, dir / "ct", {}, s.dicom->positions);
      j["input"] = "ct";
    } else {
      write_ct_int16(s.ct, dir / "ct.nii.gz");
      j["input"] = "ct.nii.gz";
    }
    if (!v.refused.empty()) j["refused"] = v.refused;
    nlohmann::json absent = nlohmann::json::array();
    for (int16_t l : v.absent) absent.push_back(std::string(label_name(l)));
    j["absent"] = absent;
    if (s.ref_aorta) {
      write_label_map(*s.ref_aorta, dir / "ref_aorta.nii.gz");
      write_label_map(*s.ref_pa, dir / "ref_pa.nii.gz");
      write_label_map(*s.ref_heart, dir / "ref_heart.nii.gz");
      write_ct_int16(*s.ref_ct, dir / "ref_ct.nii.gz");
      j["evaluate"] = "AO=ref_aorta.nii.gz PA=ref_pa.nii.gz --ct ref_ct.nii.gz --min-hu 250";
    } else {
      write_label_map(s.truth, dir / "truth.nii.gz");
      j["evaluate"] = "truth.nii.gz --map heartmesh";
    }
    std::ofstream(dir / "variant.json") << j.dump(2) << "\n";
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return e.exit_code();
  }
}
