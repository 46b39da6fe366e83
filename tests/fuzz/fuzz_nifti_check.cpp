// libFuzzer harness: our NIfTI checks on a file's own bytes (io/completeness.h): the completeness
// check (.nii and .nii.gz), the spacing check and the non-finite scan.
#include "fuzz_input.h"
#include "io/completeness.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const char* ext : {".nii", ".nii.gz"})
    heartmesh::fuzz::read_as_file(data, size, ext, [&](const std::filesystem::path& p) {
      (void)heartmesh::nifti_spacing_problem(p);
      (void)heartmesh::nifti_has_nonfinite(p);
      heartmesh::check_data_complete(p, ext, 64);
    });
  return 0;
}
