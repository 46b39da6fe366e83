// Every file a run writes into its output directory, by the stage that writes it. docs/DESIGN.md ("Stage graph")
// says what each holds; the report, the tests and the CLI name files through these constants.
#pragma once

#include <array>

namespace heartmesh::files {

// Run level (the stage loop).
inline constexpr const char* kRecipe = "recipe.json";
inline constexpr const char* kSummary = "summary.json";
/// The summary so far, written after each stage that a later run may start after.
inline constexpr const char* kStagesSummary = "summary_stages.json";

// surface
inline constexpr const char* kInitialSurface = "initial_surface.ply";

// curate
inline constexpr const char* kDiscarded = "discarded.ply";

// segment
inline constexpr const char* kClusters = "clusters.json";
inline constexpr const char* kCuratedLabels = "curated_labels.nii.gz";
inline constexpr const char* kCutVessels = "cut_vessels.ply";
/// The same vessels as a label map on the CT grid (1 = cut-off vessel): where the blood mesh's
/// caps are (caps.h).
inline constexpr const char* kCutVesselsNifti = "cut_vessels.nii.gz";
inline constexpr const char* kCuratedVtp = "curated.vtp";
inline constexpr const char* kCuratedPly = "curated.ply";
inline constexpr const char* kLabels = "labels.nii.gz";
inline constexpr const char* kLabelTable = "labels.json";
inline constexpr const char* kLabelsTotalSegmentator = "labels_totalsegmentator.nii.gz";
inline constexpr const char* kLabelTableTotalSegmentator = "labels_totalsegmentator.json";
inline constexpr const char* kCompartmentsVtp = "compartments.vtp";
inline constexpr const char* kCompartmentsPly = "compartments.ply";
inline constexpr const char* kInnerWall = "inner_wall.ply";
/// The report's 3-D view of the blood pool (render/view.h blood_view): reduced surfaces with each
/// face's atom and maximum, the atoms, curation's saddles. Read by the report stage.
inline constexpr const char* kView = "view.json";
/// One compartment's inner wall: prefix + LV|RV|LA|RA|AO|PA + suffix.
inline constexpr const char* kInnerWallOfPrefix = "inner_wall_";
inline constexpr const char* kInnerWallOfSuffix = ".ply";

// offset
inline constexpr const char* kDistanceNifti = "distance.nii.gz";
inline constexpr const char* kDistanceNrrd = "distance.nrrd";
inline constexpr const char* kDistanceRawiv = "distance.rawiv";
inline constexpr const char* kNearestCompartment = "nearest_compartment.nii.gz";
inline constexpr const char* kOuterWallPly = "outer_wall.ply";
inline constexpr const char* kOuterWallVtp = "outer_wall.vtp";

// mesh: each tetrahedral mesh is written as stem + every extension of kTetMeshExtensions
// (.pts is written with .elem: openCARP's pair).
inline constexpr const char* kWallStem = "wall";
inline constexpr const char* kBloodStem = "blood";
inline constexpr const char* kHeartStem = "heart";  ///< blood and wall in one conforming mesh
/// Each extension with the recipe's output format (OutputParams) that writes it.
struct TetMeshExtension {
  const char* ext;
  const char* format;
};
inline constexpr std::array<TetMeshExtension, 4> kTetMeshExtensions = {
    {{".msh", "msh"}, {".mesh", "mesh"}, {".elem", "carp"}, {".vtu", "vtu"}}};
inline constexpr std::array<const char*, 5> kTetMeshFiles = {".vtu", ".msh", ".mesh", ".elem", ".pts"};
inline constexpr const char* kWallVtu = "wall.vtu";
inline constexpr const char* kWallBoundaryVtp = "wall_boundary.vtp";
inline constexpr const char* kWallBoundaryStl = "wall_boundary.stl";
/// The wall as 10-node tetrahedra and as hexahedra (recipe mesh.order, mesh.hex): stem + .vtu, .msh.
inline constexpr const char* kWallOrder2Stem = "wall_order2";
inline constexpr const char* kWallHexStem = "wall_hex";
/// The valve planes of the blood mesh (valves.h): triangles tagged 31-34 (cell array "label").
inline constexpr const char* kValvesVtp = "valves.vtp";
/// The same triangles (label = tag) as PLY: read back for the report's view by a run resumed later.
inline constexpr const char* kValvesPly = "valves.ply";
/// The blood mesh's caps (caps.h): triangles tagged 101, 102, ... (cell array "label").
inline constexpr const char* kCapsVtp = "caps.vtp";
/// The tag table (tags.h): every mesh label and surface tag, its name, Gmsh group and files.
inline constexpr const char* kTagTable = "tags.json";

// fibres: the ventricles' model, written as stem.vtu (with the fields), stem.msh, stem.pts/.elem and
// stem.lon (openCARP), and stem + "_" + surface + .surf/.vtx for each of kVentricleSurfaces.
inline constexpr const char* kVentriclesStem = "ventricles";
inline constexpr const char* kVentriclesVtu = "ventricles.vtu";
inline constexpr const char* kVentriclesLon = "ventricles.lon";
inline constexpr std::array<const char*, 9> kVentricleSurfaces = {
    "lv_endocardium",    "rv_endocardium", "rv_septum",         "epicardium", "mitral_annulus",
    "tricuspid_annulus", "aortic_annulus", "pulmonary_annulus", "base"};
inline constexpr std::array<const char*, 2> kCarpSurfaceExtensions = {".surf", ".vtx"};
/// The ventricles' model as an svMultiPhysics mesh-complete folder (mesh_io.h write_mesh_complete).
inline constexpr const char* kVentriclesMeshComplete = "ventricles-mesh-complete";
/// The blood mesh as a mesh-complete folder (recipe mesh.blood_mesh_complete).
inline constexpr const char* kBloodMeshComplete = "blood-mesh-complete";

// surfaces: in kSurfacesDir, <name>.ply (and .vtp, .stl by the output formats) for each compartment
// present (LV..PA), the blood pool and the outer wall, and the compartments together in one .vtp.
inline constexpr const char* kSurfacesDir = "surfaces";
inline constexpr const char* kSurfacesBlood = "blood";
inline constexpr const char* kSurfacesOuterWall = "outer_wall";
inline constexpr const char* kSurfacesCompartmentsVtp = "compartments.vtp";

// report
inline constexpr const char* kReport = "report.html";

}  // namespace heartmesh::files
