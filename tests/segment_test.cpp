#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <numeric>
#include <tuple>

#include "heartmesh/error.h"
#include "heartmesh/flow.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/surface.h"
#include "helpers.h"
#include "reference_metrics.h"
#include "segment/atom_graph.h"
#include "segment/vein_stubs.h"
#include "segment/wall_probe.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

/// Dice per compartment (heartmesh labels) of `ours` against `truth` mapped by `to_ours`.
std::array<double, 7> dice(const LabelMap& truth, const LabelMap& ours, int16_t (*to_ours)(int)) {
  std::array<double, 7> inter{}, a{}, b{}, d{};
  for (size_t i = 0; i < truth.data.size(); ++i) {
    const int t = to_ours(truth.data[i]), o = ours.data[i];
    if (is_compartment(t)) a[size_t(t)] += 1;
    if (is_compartment(o)) b[size_t(o)] += 1;
    if (is_compartment(t) && t == o) inter[size_t(t)] += 1;
  }
  for (int l = kLV; l <= kPA; ++l) d[size_t(l)] = 2 * inter[size_t(l)] / std::max(1.0, a[size_t(l)] + b[size_t(l)]);
  return d;
}

int16_t same(int l) { return static_cast<int16_t>(l); }
int16_t from_mmwhs(int l) { return from_totalsegmentator(l); }

void expect_all_above(const std::array<double, 7>& d, double bar, const std::string& what) {
  std::string line = what + ":";
  for (int l = kLV; l <= kPA; ++l)
    line += " " + std::string(label_name(l)) + " " + std::to_string(d[size_t(l)]).substr(0, 5);
  std::printf("%s\n", line.c_str());
  for (int l = kLV; l <= kPA; ++l) EXPECT_GE(d[size_t(l)], bar) << what << " " << label_name(l);
}

}  // namespace

class SegmentPhantom : public ::testing::TestWithParam<int> {};

TEST_P(SegmentPhantom, EveryCompartmentHasDiceAbove095) {
  PhantomParams p;
  p.size = GetParam() == 0 ? phantom_size("small") : std::array<int64_t, 3>{224, 224, 184};  // 1.4 mm, 1.0 mm
  p.noise_hu = 20;
  const Phantom ph = make_phantom(p);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir.path, "segment");
  expect_all_above(dice(ph.labels, read_label_map(dir / "labels.nii.gz"), same), 0.95,
                   "phantom " + std::to_string(ph.ct.grid.spacing.x).substr(0, 4) + " mm");
}

INSTANTIATE_TEST_SUITE_P(TwoResolutions, SegmentPhantom, ::testing::Values(0, 1));

TEST(SegmentMmwhs, RealAnatomyEveryCompartmentAbove090) {
  HEARTMESH_REQUIRE_DATA(path, "mmwhs-labels/mmwhs.nii.gz");
  const LabelMap truth = read_label_map(path);
  const Volume ct = ct_from_labels(truth, mmwhs_ct_params());
  TempDir dir;
  run_pipeline(ct, Recipe{}, dir.path, "segment");
  expect_all_above(dice(truth, read_label_map(dir / "labels.nii.gz"), from_mmwhs), 0.90, "mmwhs-labels CT");
  // The same anatomy resampled to the real CT's 1.5 mm, judged against the truth sampled at the
  // new voxels (measured: LV 0.950 RV 0.956 LA 0.986 RA 0.977 AO 0.959 PA 0.952; at 1.0 mm LV
  // 0.924, 0.75 mm 0.957, with 40 HU more noise 0.958).
  run_pipeline(resample(ct, 1.5), Recipe{}, dir / "coarse", "segment");
  const LabelMap coarse = read_label_map(dir / "coarse/labels.nii.gz");
  LabelMap truth_coarse(coarse.grid);
  for (int64_t k = 0; k < coarse.grid.size[2]; ++k)
    for (int64_t j = 0; j < coarse.grid.size[1]; ++j)
      for (int64_t i = 0; i < coarse.grid.size[0]; ++i)
        truth_coarse.at(i, j, k) = sample_nearest(truth, coarse.grid.to_physical({double(i), double(j), double(k)}));
  expect_all_above(dice(truth_coarse, coarse, from_mmwhs), 0.90, "mmwhs-labels CT at 1.5 mm");
}

namespace {
/// Segments the small phantom into dir/a, moves the first atom listed under `from` to `to` in
/// its recipe, replays that into dir/b, and checks that exactly voxels of `from_label` became
/// `to_label` (and some did). Returns the edited recipe.
nlohmann::json move_one_atom(const TempDir& dir, const Volume& ct, const char* from, const char* to, int16_t from_label,
                             int16_t to_label) {
  run_pipeline(ct, Recipe{}, dir / "a", "segment");
  nlohmann::json recipe;
  std::ifstream(dir / "a/recipe.json") >> recipe;
  auto& list = recipe["segment"]["assignments"][from];
  EXPECT_FALSE(list.empty());
  if (list.empty()) return recipe;
  recipe["segment"]["assignments"][to].push_back(list[0]);
  list.erase(list.begin());
  std::ofstream(dir / "edited.json") << recipe.dump(1);
  run_pipeline(ct, Recipe::load(dir / "edited.json"), dir / "b", "segment");
  const LabelMap a = read_label_map(dir / "a/labels.nii.gz"), b = read_label_map(dir / "b/labels.nii.gz");
  int64_t changed = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (a.data[i] == b.data[i]) continue;
    ++changed;
    EXPECT_EQ(a.data[i], from_label);
    EXPECT_EQ(b.data[i], to_label);
    if (a.data[i] != from_label || b.data[i] != to_label) break;
  }
  EXPECT_GT(changed, 0);
  return recipe;
}
}  // namespace

TEST(SegmentRecipe, EditingOneAssignmentChangesExactlyThatCompartment) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  TempDir dir;
  move_one_atom(dir, ph.ct, "LA", "LV", kLA, kLV);
  // Replaying the unedited recipe gives identical files.
  run_pipeline(ph.ct, Recipe::load(dir / "a/recipe.json"), dir / "c", "segment");
  EXPECT_EQ(read_label_map(dir / "c/labels.nii.gz").data, read_label_map(dir / "a/labels.nii.gz").data);
}

TEST(SegmentRecipe, ImpossibleAssignmentsAreErrors) {
  using J = nlohmann::json;
  EXPECT_THROW(Recipe::from_json(J{{"segment", {{"assignments", {{"LX", {{1, 2, 3}}}}}}}}), InvalidInput);
  EXPECT_THROW(Recipe::from_json(J{{"segment", {{"assignments", {{"LV", {{1, 2}}}}}}}}), InvalidInput);
  PhantomParams p;
  p.size = phantom_size("tiny");
  const Phantom ph = make_phantom(p);
  Recipe r;
  r.segment.assignments = std::vector<PieceAssignment>{{{1000, 1000, 1000}, kLV}};
  TempDir dir;
  EXPECT_THROW(run_pipeline(ph.ct, r, dir.path, "segment"), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json"));
}

TEST(SegmentOrientation, RasVoxelOrderGivesTheSameCompartments) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  // The same scan stored with i and j reversed (RAS-style voxel order): same physical voxels.
  Volume flipped(ph.ct.grid);
  const auto& g = ph.ct.grid;
  flipped.grid.origin = g.to_physical({double(g.size[0] - 1), double(g.size[1] - 1), 0});
  flipped.grid.direction = g.direction * Mat3{{-1, 0, 0, 0, -1, 0, 0, 0, 1}};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) flipped.at(g.size[0] - 1 - i, g.size[1] - 1 - j, k) = ph.ct.at(i, j, k);
  TempDir dir;
  run_pipeline(ph.ct, Recipe{}, dir / "lps", "segment");
  run_pipeline(flipped, Recipe{}, dir / "ras", "segment");
  const LabelMap a = read_label_map(dir / "lps/labels.nii.gz"), b = read_label_map(dir / "ras/labels.nii.gz");
  LabelMap back(a.grid);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) back.at(i, j, k) = b.at(g.size[0] - 1 - i, g.size[1] - 1 - j, k);
  expect_all_above(dice(a, back, same), 0.99, "LPS vs RAS voxel order");
}

TEST(SegmentWholeHeart, ExperimentalWholeHeartLabellingOnThePhantom) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  Recipe r;
  r.segment.whole_heart = true;
  TempDir dir;
  run_pipeline(ph.ct, r, dir.path, "segment");
  expect_all_above(dice(ph.labels, read_label_map(dir / "labels.nii.gz"), same), 0.95,
                   "whole-heart labelling, phantom");
}

// "none" in the recipe takes an atom out of every compartment (how a vein is recorded), and only
// that atom's voxels change.
TEST(SegmentRecipe, AssigningAnAtomToNoneRemovesExactlyIt) {
  PhantomParams p;
  p.size = phantom_size("small");
  const Phantom ph = make_phantom(p);
  TempDir dir;
  const nlohmann::json recipe = move_one_atom(dir, ph.ct, "PA", "none", kPA, 0);
  // The edited recipe written back keeps the atom under "none".
  nlohmann::json written;
  std::ifstream(dir / "b/recipe.json") >> written;
  EXPECT_EQ(written["segment"]["assignments"]["none"].size(), recipe["segment"]["assignments"]["none"].size());
  // The atom leaves the curated heart as well (exactly the voxels it leaves PA for), and is drawn
  // as a vessel cut off.
  const LabelMap la = read_label_map(dir / "a/labels.nii.gz"), lb = read_label_map(dir / "b/labels.nii.gz");
  const LabelMap ca = read_label_map(dir / "a/curated_labels.nii.gz"),
                 cb = read_label_map(dir / "b/curated_labels.nii.gz");
  int64_t removed = 0, wrong = 0;
  for (size_t i = 0; i < ca.data.size(); ++i) {
    const bool cut = la.data[i] == kPA && lb.data[i] == 0;
    removed += cut && ca.data[i] > 0;
    wrong += cb.data[i] != (cut ? int16_t(0) : ca.data[i]);
  }
  EXPECT_GT(removed, 0);
  EXPECT_EQ(wrong, 0);
  EXPECT_TRUE(read_surface(dir / "a/cut_vessels.ply").triangles.empty());
  EXPECT_FALSE(read_surface(dir / "b/cut_vessels.ply").triangles.empty());
}

namespace {
/// A hand-made atom graph: lumens of widths `h` (mm, volume 1 mL per mm), joined by passages
/// (atom, atom, width in mm).
/// Centres default to (i, 0, 0); saddles lie midway between the two centres.
segment_detail::AtomGraph atom_graph(const std::vector<double>& h,
                                     const std::vector<std::tuple<int, int, double>>& passages,
                                     const std::vector<Vec3>& centres = {}) {
  segment_detail::AtomGraph g;
  for (size_t i = 0; i < h.size(); ++i) {
    g.atoms.push_back(static_cast<int32_t>(i));
    g.volume.push_back(1000.0 * h[i]);
    g.centre.push_back(centres.empty() ? Vec3{double(i), 0, 0} : centres[i]);
    g.moment.push_back({});
    g.h.push_back(h[i]);
  }
  g.adj.resize(h.size());
  g.at.resize(h.size());
  for (const auto& [a, b, w] : passages) {
    g.adj[size_t(a)].push_back({b, w * w});
    g.adj[size_t(b)].push_back({a, w * w});
    g.at[size_t(a)].push_back((g.centre[size_t(a)] + g.centre[size_t(b)]) * 0.5);
    g.at[size_t(b)].push_back((g.centre[size_t(a)] + g.centre[size_t(b)]) * 0.5);
  }
  return g;
}
}  // namespace

// The vein rule on a hand-made atom graph shaped like the real CT's right heart: RV and RA
// chambers; a vessel region holding the pulmonary trunk and branches (leaving the RV through an
// 8.4 mm passage) and the superior vena cava (entering the RA through a 7.1 mm ostium, touching
// the right pulmonary branch through 8 mm).
TEST(SegmentVein, AVeinInTheVesselsRegionIsSplitOffAndAnArteryTouchingTheAtriumIsNot) {
  using namespace segment_detail;
  const auto make = [](double svc_ostium) {
    // RV RA trunk bifurcation rPA svc svc2
    std::vector<std::tuple<int, int, double>> p{{0, 1, 15.5},   // tricuspid
                                                {0, 2, 8.4},    // RV outflow into the trunk
                                                {2, 3, 9.5},    // trunk - bifurcation
                                                {3, 4, 8.5},    // bifurcation - right PA
                                                {4, 5, 8.0},    // right PA touches the SVC
                                                {5, 6, 10.0}};  // along the SVC
    if (svc_ostium > 0) p.push_back({1, 5, svc_ostium});        // SVC into the RA
    return atom_graph({14.4, 18.6, 11.7, 10.6, 9.0, 11.2, 10.8}, p);
  };
  const std::vector<int8_t> start{kVentricleRole, kAtriumRole, kVesselRole, kVesselRole,
                                  kVesselRole,    kVesselRole, kVesselRole};
  {
    std::vector<int8_t> role = start;
    split_vein(make(7.1), role);
    EXPECT_EQ(role, (std::vector<int8_t>{kVentricleRole, kAtriumRole, kVesselRole, kVesselRole, kVesselRole, kCutRole,
                                         kCutRole}));
  }
  {
    // The same vessel touching the atrium through a narrow contact (2 mm for an 11 mm lumen) is
    // an artery passing by, not a vein's ostium: nothing changes.
    std::vector<int8_t> role = start;
    split_vein(make(2.0), role);
    EXPECT_EQ(role, start);
  }
  {
    // A vessel region that does not touch the atrium: nothing changes.
    std::vector<int8_t> role = start;
    split_vein(make(0.0), role);
    EXPECT_EQ(role, start);
  }
}

// The real CT at 1.0 mm: a pass lies between the vena cava's mouth (h 8.7, opening into the RA
// through 8 mm) and its body (h 11.3), which touches the right pulmonary artery more widely (8.0
// mm) than its own mouth (7.6 mm). The first split cuts the mouth alone; the body, wider than the
// mouth, is the next seed and is cut too. The right pulmonary artery (h 9, narrower than the
// body it touches) stays in the vessel.
TEST(SegmentVein, AVeinCutAtItsMouthIsFollowedIntoItsWiderBodyButNotIntoTheArteryBesideIt) {
  using namespace segment_detail;
  // RV RA trunk bifurcation rPA svc svc2 mouth
  const AtomGraph g =
      atom_graph({14.4, 18.6, 11.7, 10.6, 9.0, 11.3, 10.8, 8.7}, {{0, 1, 15.5},   // tricuspid
                                                                  {0, 2, 8.4},    // RV outflow
                                                                  {2, 3, 9.5},    // trunk - bifurcation
                                                                  {3, 4, 9.0},    // bifurcation - right PA
                                                                  {4, 5, 8.0},    // right PA touches the SVC
                                                                  {5, 6, 10.0},   // along the SVC
                                                                  {5, 7, 7.6},    // SVC body - mouth
                                                                  {7, 1, 8.0}});  // mouth into the RA
  std::vector<int8_t> role{kVentricleRole, kAtriumRole, kVesselRole, kVesselRole,
                           kVesselRole,    kVesselRole, kVesselRole, kVesselRole};
  split_vein(g, role);
  EXPECT_EQ(role, (std::vector<int8_t>{kVentricleRole, kAtriumRole, kVesselRole, kVesselRole, kVesselRole, kCutRole,
                                       kCutRole, kCutRole}));
}

// Veins hanging off the atrium: a pulmonary vein (7 mm lumen) joined to a 20 mm atrial body
// through a 5 mm passage (narrower than a third of 20 mm) leaves the atrium; an appendage-like
// pouch joined through 9 mm, and the atrium's own sub-lumens joined widely, stay.
TEST(SegmentVein, TubesHangingOffTheAtriumThroughNarrowPassagesAreVeins) {
  using namespace segment_detail;
  const std::vector<double> h{20, 18, 7, 6.5, 9};  // body, body, vein, vein further out, pouch
  const AtomGraph g = atom_graph(h, {{0, 1, 16},   // within the body
                                     {1, 2, 5},    // vein ostium
                                     {2, 3, 6},    // along the vein
                                     {0, 4, 9}});  // the pouch's neck
  std::vector<int8_t> role(h.size(), kAtriumRole);
  split_atrial_vein(g, role);
  EXPECT_EQ(role, (std::vector<int8_t>{kAtriumRole, kAtriumRole, kCutRole, kCutRole, kAtriumRole}));
  // Other roles are left alone.
  std::vector<int8_t> other(h.size(), kVentricleRole);
  split_atrial_vein(g, other);
  EXPECT_EQ(other, std::vector<int8_t>(h.size(), kVentricleRole));
}

namespace {
/// A hand-made vessel graph (LPS, z superior) for step 8: atom 0 is the ventricle at (0, 0, -25);
/// add() appends an atom joined to `from` through a passage of width w and returns its id.
struct VesselGraph {
  std::vector<double> h{20};
  std::vector<Vec3> c{{0, 0, -25}};
  std::vector<std::tuple<int, int, double>> p;
  int add(double hh, const Vec3& cc, int from, double w) {
    h.push_back(hh);
    c.push_back(cc);
    p.push_back({from, int(h.size()) - 1, w});
    return int(h.size()) - 1;
  }
  /// The trunk: `n` atoms (h 10, 10 mm apart) rising 60 mm from the root above the ventricle,
  /// across 40 mm, then down; ids 1..n.
  void trunk(int n) {
    for (int k = 0; k < n; ++k)
      add(10, k < 7 ? Vec3{0, 0, 10.0 * k} : (k < 12 ? Vec3{0, 10.0 * (k - 6), 60} : Vec3{0, 50, 60 - 10.0 * (k - 11)}),
          k == 0 ? 0 : k, k == 0 ? 9 : 8);
  }
  /// A branch of `n` atoms (h 4) leaving trunk atom 9 at (0, 20, 60) upwards at right angles.
  void branch(int n) {
    for (int k = 0, from = 9; k < n; ++k) from = add(4, {0, 20, 75.0 + 10 * k}, from, 3.5);
  }
  /// Runs split_artery_branches: the trunk must be atoms 1..trunk_atoms and exactly the atoms
  /// from first_cut on must be cut.
  void expect(int trunk_atoms, size_t first_cut, const std::string& what) const {
    using namespace segment_detail;
    const AtomGraph g = atom_graph(h, p, c);
    std::vector<int8_t> role(h.size(), kVesselRole);
    role[0] = kVentricleRole;
    std::vector<int32_t> trunk;
    split_artery_branches(g, role, &trunk);
    std::vector<int32_t> expected_trunk(static_cast<size_t>(trunk_atoms));
    std::iota(expected_trunk.begin(), expected_trunk.end(), 1);
    EXPECT_EQ(trunk, expected_trunk) << what;
    for (size_t a = 0; a < h.size(); ++a) {
      const int8_t want = a == 0 ? kVentricleRole : (a >= first_cut ? kCutRole : kVesselRole);
      EXPECT_EQ(role[a], want) << "atom " << a << ", " << what;
    }
  }
};
}  // namespace

// Branches of the aorta on a hand-made graph (LPS, z superior): a 20-atom trunk (h 10 mm, 10 mm
// apart) rising from the root above the ventricle, then turning down past it (the arch and the
// descending aorta); beside it a second lumen (h 8, running alongside for 50 mm, as a
// dissection's); a bulge of the wall (h 6); and a branch (h 4) leaving the arch upwards, at right
// angles, for 50 mm. Only the branch is cut off, whatever the passages' widths (all are narrow
// here). With a longer branch (the scan showing more of it than of the descending aorta) the
// trunk still ends below the root.
TEST(SegmentBranches, ABranchRunningAwayFromTheTrunkIsCutAndLumensBesideItAreNot) {
  for (const int branch_atoms : {5, 15}) {
    VesselGraph v;
    v.trunk(20);                                                      // atoms 1-20, down to z = -10
    for (int k = 0, from = 3; k < 6; ++k)                             // second lumen: atoms 21-26,
      from = v.add(8, {18, 0, 20.0 + 10 * k}, from, k == 0 ? 5 : 7);  // touching trunk atom 3
    v.add(6, {0, 14, 10}, 2, 5);                                      // bulge: atom 27 on trunk atom 2
    v.branch(branch_atoms);                                           // atoms 28-
    v.expect(20, 28, "branch of " + std::to_string(branch_atoms) + " atoms");
  }
}

// The same aorta in a scan (or at a voxel size) where its descending part ends above the root,
// with a short stub (a coronary artery's start) just below the root: the stub is not the far end
// of the trunk (real CT at 2.0 mm: the trunk was the root and its neighbour, and 84 mL of the
// aorta were cut as a branch); the arch branch is still cut.
TEST(SegmentBranches, ADescendingAortaEndingAboveTheRootIsStillTheTrunk) {
  VesselGraph v;
  v.trunk(15);                   // atoms 1-15, down to z = 30
  v.add(3, {6, 0, -4}, 1, 2.5);  // stub: atom 16 just below the root
  v.branch(5);                   // atoms 17-21
  v.expect(15, 17, "descending aorta ending above the root");
}

// Step 7 on a hand-made graph: one tube of one width (passages all 11 mm) from the ventricle's
// body (atom 0) through its outflow tract (1, 2) and two atoms walled like the artery (3, 4)
// into the artery (5, 6); atom 7 lies inside the tube (no outer wall) with its widest passage to
// atom 4; atom 8 is a thin-walled pouch of the body, away from the artery. The artery takes 3, 4
// and 7 and stops at the outflow tract's muscle.
TEST(SegmentWalls, TheArteryTakesTheVentricleAtomsWalledLikeItUpToTheMuscle) {
  using namespace segment_detail;
  AtomGraph g = atom_graph(
      {14, 12, 11.5, 11.5, 11.5, 11, 10, 11, 6},
      {{0, 1, 11}, {1, 2, 11}, {2, 3, 11}, {3, 4, 11}, {4, 5, 11}, {5, 6, 10}, {4, 7, 11}, {2, 7, 9}, {0, 8, 5}});
  const std::vector<double> share{0.02, 0.10, 0.15, 0.50, 0.45, 0.50, 0.60, -1, 0.90};
  for (double f : share) {
    const double area = f < 0 ? 0.0 : 100.0;
    g.wall_outer.push_back(area);
    g.wall_fat.push_back(f < 0 ? 0.0 : f * area);
  }
  g.wall_outer[0] = 1000;  // the body's wall dominates the ventricle's share (0.15)
  g.wall_fat[0] = 20;
  std::vector<int8_t> start(9, kVentricleRole);
  start[5] = start[6] = kVesselRole;
  std::vector<int8_t> role = start;
  EXPECT_DOUBLE_EQ(artery_beyond_muscle(g, role), g.volume[3] + g.volume[4] + g.volume[7]);
  std::vector<int8_t> want = start;
  want[3] = want[4] = want[7] = kVesselRole;
  EXPECT_EQ(role, want);
  // Without probes, or when the vessel is not walled more thinly than the ventricle, nothing moves.
  AtomGraph none = g;
  none.wall_outer.clear();
  none.wall_fat.clear();
  role = start;
  EXPECT_EQ(artery_beyond_muscle(none, role), 0.0);
  EXPECT_EQ(role, start);
  AtomGraph thick = g;
  thick.wall_fat[5] = thick.wall_fat[6] = 0;
  role = start;
  artery_beyond_muscle(thick, role);
  EXPECT_EQ(role, start);
}

// Step 7 the other way, for the pulmonary trunk (free-standing in the pericardial fat): the
// clustering gave the artery the ventricle's outflow tract (atoms 1, 2: muscle-walled, wider than
// the artery's seed 3) and the unprobed atom 6 inside it. They go back to the ventricle; atom 5,
// muscle-walled but narrower than the artery (its root beside the aorta), stays, and so does all
// of it for the aorta (not free-standing).
TEST(SegmentWalls, AFreeStandingArteryGivesBackTheOutflowTractItsMuscleWalls) {
  using namespace segment_detail;
  AtomGraph g = atom_graph({14, 12, 11.5, 10, 9.5, 9.8, 11},
                           {{0, 1, 11.5}, {1, 2, 11}, {2, 3, 9.5}, {3, 4, 9}, {0, 5, 8}, {1, 6, 10.5}, {6, 3, 7}});
  const std::vector<double> share{0.02, 0.05, 0.05, 0.6, 0.6, 0.05, -1};
  for (double f : share) {
    const double area = f < 0 ? 0.0 : 100.0;
    g.wall_outer.push_back(area);
    g.wall_fat.push_back(f < 0 ? 0.0 : f * area);
  }
  g.wall_outer[0] = 1000;  // the body's wall: the ventricle's share 0.02, the artery's 0.27
  g.wall_fat[0] = 20;
  std::vector<int8_t> start(7, kVesselRole);
  start[0] = kVentricleRole;
  std::vector<int8_t> role = start;
  EXPECT_DOUBLE_EQ(artery_beyond_muscle(g, role, 3, /*free_standing=*/true),
                   -(g.volume[1] + g.volume[2] + g.volume[6]));
  std::vector<int8_t> want = start;
  want[1] = want[2] = want[6] = kVentricleRole;
  EXPECT_EQ(role, want);
  role = start;
  EXPECT_DOUBLE_EQ(artery_beyond_muscle(g, role, 3, /*free_standing=*/false), 0.0);
  EXPECT_EQ(role, start);
}

// The wall probes on an analytic CT: a blood tube (r = 6 mm, 400 HU) whose lower half is
// sleeved in 5 mm of muscle (120 HU) and whose upper half has a 1.5 mm wall with fat (-100 HU)
// beyond; a second tube runs beside the upper half, 1.5 mm of wall away (probes that land in it
// are left out).
// 3 mm beyond the wall the lower half reads muscle, the upper half fat.
TEST(SegmentWalls, ProbesReadFatBeyondAThinWallAndMuscleBeyondAThickOne) {
  const double r = 6;
  const Grid g = box_grid({-20, -20, -32}, {20, 20, 32}, 0.5);
  Volume ct(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        const double d = std::hypot(p.x, p.y), d2 = std::hypot(p.x - 13.5, p.y);
        float v = -100;
        if (std::abs(p.z) > 28)
          v = -100;
        else if (d < r || (p.z > 5 && d2 < r))
          v = 400;
        else if (d < r + (p.z < 0 ? 5.0 : 1.5))
          v = 120;
        ct.at(i, j, k) = v;
      }
  const double iso = 260;
  const FlowComplex fc = build_flow(extract_surface(ct, iso));
  std::vector<char> all(fc.maxima.size(), 1);
  const segment_detail::WallProbes w = segment_detail::probe_walls(fc, all, ct, iso);
  double outer[2] = {0, 0}, fat[2] = {0, 0};
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    const Vec3& c = fc.maxima[m].centroid;
    if (!fc.maxima[m].in || std::hypot(c.x, c.y) > r || std::abs(c.z) < 8 || std::abs(c.z) > 20) continue;
    const int half = c.z > 0;
    outer[half] += w.outer[m];
    fat[half] += w.fat[m];
  }
  ASSERT_GT(outer[0], 0);
  ASSERT_GT(outer[1], 0);
  EXPECT_LT(fat[0] / outer[0], 0.02) << "muscle beyond the thick wall";
  // About 11 % of the upper half's probes land in the other tube; counted as not fat they would
  // bring the share below 0.9.
  EXPECT_GT(fat[1] / outer[1], 0.98) << "fat beyond the thin wall, probes into the other tube left out";
}

namespace {
double capsule_sdf(const Vec3& p, const Vec3& a, const Vec3& b, double r) {
  const Vec3 u = b - a;
  const double s = std::clamp(dot(p - a, u) / norm2(u), 0.0, 1.0);
  return norm(p - (a + u * s)) - r;
}

// An atrium (ball of radius R at the origin) with a vein (tube of radius r_vein along +x to
// vein_end) and an appendage (tube of radius r_app along -y to -app_end), as a flow complex: the
// vein's atoms beyond x = x_cut are cut off (`cut`), every other inside tetrahedron is `atrium`.
struct AtriumWithVein {
  FlowComplex fc;
  std::vector<int16_t> label;
  std::vector<char> cut, none;
  std::vector<Vec3> cen;  // tetrahedron centroids
};
AtriumWithVein atrium_with_vein(double R, double r_vein, double vein_end, double r_app, double app_end, double x_cut,
                                int16_t atrium, const Grid& g) {
  AtriumWithVein a;
  a.fc = build_flow(implicit_surface(g, [&](const Vec3& p) {
    return std::min({norm(p) - R, capsule_sdf(p, {0, 0, 0}, {vein_end, 0, 0}, r_vein),
                     capsule_sdf(p, {0, 0, 0}, {0, -app_end, 0}, r_app)});
  }));
  const FlowComplex& fc = a.fc;
  a.label.assign(fc.tets.size(), 0);
  a.cut.assign(fc.tets.size(), 0);
  a.none.assign(fc.tets.size(), 0);
  a.cen.resize(fc.tets.size());
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const auto& q = fc.tets[t];
    a.cen[t] =
        (fc.points[size_t(q[0])] + fc.points[size_t(q[1])] + fc.points[size_t(q[2])] + fc.points[size_t(q[3])]) / 4.0;
    if (!fc.tet_in(int32_t(t))) continue;
    if (fc.maxima[size_t(fc.manifold[t])].center.x > x_cut)
      a.cut[t] = 1;
    else
      a.label[t] = atrium;
  }
  return a;
}

/// Volumes of an atrium's regions and of their cut part. `region` maps a tetrahedron's centroid
/// to 0 body, 1 the vein's stub, 2 the appendage, or -1 none of them. Checks that only the
/// atrium's tetrahedra are cut; `deepest` is the smallest x of a cut tetrahedron's centroid.
struct RegionCut {
  std::array<double, 3> all{}, cut{};
  double deepest = 1e9;
  void print() const {
    std::printf(
        "atrium body %.0f mm3 (%.2f %% cut), vein stub %.0f mm3 (%.1f %% cut), appendage %.0f mm3 (%.2f %% cut)",
        all[0], 100 * cut[0] / all[0], all[1], 100 * cut[1] / all[1], all[2], 100 * cut[2] / all[2]);
  }
};
template <class Region>
RegionCut region_cut(const AtriumWithVein& a, int16_t atrium, const std::vector<int32_t>& cut, const Region& region) {
  std::vector<char> is_cut(a.fc.tets.size(), 0);
  for (int32_t t : cut) is_cut[size_t(t)] = 1;
  RegionCut rc;
  for (size_t t = 0; t < a.fc.tets.size(); ++t) {
    if (a.label[t] != atrium) {
      EXPECT_FALSE(is_cut[t]) << "only the atrium's tetrahedra";
      continue;
    }
    if (is_cut[t]) rc.deepest = std::min(rc.deepest, a.cen[t].x);
    const int k = region(a.cen[t]);
    if (k < 0) continue;
    rc.all[size_t(k)] += a.fc.volume[t];
    rc.cut[size_t(k)] += is_cut[t] * a.fc.volume[t];
  }
  return rc;
}
}  // namespace

TEST(SegmentVeinStubs, AVeinsStubInsideTheAtriumsManifoldsIsCutAtTheBodyAndAnAppendageIsNot) {
  // An atrium (ball R = 10) with a vein (tube r = 2.5 along +x) and an appendage (tube r = 2.5
  // along -y). The vein's atoms beyond x = R + 8 are cut off; everything else is the atrium.
  const double R = 10, r = 2.5;
  const AtriumWithVein a = atrium_with_vein(R, r, 30, r, 30, R + 8, kLA, box_grid({-13, -34, -13}, {34, 13, 13}, 0.4));
  EXPECT_TRUE(segment_detail::vein_stubs(a.fc, a.label, a.none, kLA).empty()) << "no cut vessel, no stub";
  const std::vector<int32_t> stubs = segment_detail::vein_stubs(a.fc, a.label, a.cut, kLA);
  ASSERT_FALSE(stubs.empty());
  EXPECT_TRUE(std::is_sorted(stubs.begin(), stubs.end()));
  const RegionCut rc = region_cut(a, kLA, stubs, [&](const Vec3& c) {
    return norm(c) < R - 1 ? 0 : c.x > R + 1 ? 1 : c.y < -R - 1 ? 2 : -1;
  });
  rc.print();
  std::printf("\n");
  ASSERT_GT(rc.all[1], 0.5 * M_PI * r * r * 7) << "the atrium's atoms reach into the vein (the test's premise)";
  EXPECT_GT(rc.cut[1], 0.95 * rc.all[1]);
  EXPECT_LT(rc.cut[0], 0.002 * rc.all[0]);
  EXPECT_EQ(rc.cut[2], 0.0);
}

TEST(SegmentVeinTubes, AWideVeinIsCutWhereItOpensIntoTheAtriumAndNeitherTheBodyNorAnAppendageIs) {
  // An atrium (ball R = 12) with a wide vein (tube r = 8 along +x, as wide as the body's balls,
  // so step 9 cannot see its stub) and an appendage (tube r = 4 along -y). The vein's atoms
  // beyond x = R + 8 are cut off; everything else is the atrium. The vein meets the ball at
  // x = sqrt(R^2 - r^2) = 8.9, where the lumen's section starts to grow.
  const double R = 12, r = 8, x_ostium = std::sqrt(R * R - r * r);
  const AtriumWithVein a = atrium_with_vein(R, r, 40, 4, 25, R + 8, kRA, box_grid({-15, -28, -15}, {42, 15, 15}, 0.4));
  EXPECT_TRUE(segment_detail::vein_tubes(a.fc, a.label, a.none, kRA).empty()) << "no cut vessel, no tube";
  EXPECT_TRUE(segment_detail::vein_tubes(a.fc, a.label, a.cut, kLA).empty()) << "only the atrium asked for";
  const std::vector<int32_t> tubes = segment_detail::vein_tubes(a.fc, a.label, a.cut, kRA);
  ASSERT_FALSE(tubes.empty());
  EXPECT_TRUE(std::is_sorted(tubes.begin(), tubes.end()));
  const RegionCut rc = region_cut(a, kRA, tubes, [&](const Vec3& c) {
    return norm(c) < R - 1 && c.x < x_ostium - 2 ? 0 : c.x > R + 0.5 ? 1 : c.y < -R - 1 ? 2 : -1;
  });
  rc.print();
  std::printf(", cut from x = %.2f (ostium at %.2f)\n", rc.deepest, x_ostium);
  ASSERT_GT(rc.all[1], 0.5 * M_PI * r * r * 5) << "the atrium's atoms reach into the vein (the test's premise)";
  EXPECT_GT(rc.cut[1], 0.95 * rc.all[1]);
  EXPECT_EQ(rc.cut[0], 0.0);
  EXPECT_EQ(rc.cut[2], 0.0);
  EXPECT_GT(rc.deepest, x_ostium - 2) << "the cut stops at the ostium";
}

TEST(SegmentBranches, VesselLumensNotConnectedToTheTrunkAreCut) {
  // A coronary artery's piece (h 4, 2 atoms) named vessel but joined only to the ventricle (atom
  // 0), not to the trunk through vessel atoms: it is no part of the aorta's tube, however short.
  VesselGraph v;
  v.trunk(20);                                 // atoms 1-20
  const int a = v.add(4, {15, 0, -20}, 0, 3);  // atom 21, beside the ventricle
  v.add(4, {15, 0, -12}, a, 3.5);              // atom 22
  v.expect(20, 21, "a vessel piece off the trunk's part");
}
