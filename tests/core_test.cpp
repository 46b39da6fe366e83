// The shared building blocks of src/core: union-find, vertex -> simplex tables, atomic writes and
// strict JSON sections.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "core/atomic_file.h"
#include "core/json_section.h"
#include "core/union_find.h"
#include "core/vertex_simplices.h"
#include "heartmesh/error.h"
#include "helpers.h"

using namespace heartmesh;
using heartmesh::test::TempDir;

TEST(UnionFind, ThePartitionAndItsRootsDoNotDependOnTheOrderOfUnions) {
  // 200 elements, 150 random unions, applied in two different orders: unite keeps the smaller
  // root, so every element ends in the same set under the same root (its set's smallest member).
  std::mt19937 rng(3);
  std::uniform_int_distribution<int32_t> pick(0, 199);
  std::vector<std::pair<int32_t, int32_t>> pairs;
  for (int i = 0; i < 150; ++i) pairs.push_back({pick(rng), pick(rng)});
  UnionFind a(200), b(200);
  for (const auto& [x, y] : pairs) a.unite(x, y);
  for (auto it = pairs.rbegin(); it != pairs.rend(); ++it) b.unite(it->second, it->first);
  std::vector<int32_t> smallest(200);
  for (int32_t v = 0; v < 200; ++v) smallest[static_cast<size_t>(v)] = v;
  // The smallest member of each set, by brute force over the pairs (repeated relaxation).
  for (bool changed = true; changed;) {
    changed = false;
    for (const auto& [x, y] : pairs) {
      const int32_t m = std::min(smallest[static_cast<size_t>(x)], smallest[static_cast<size_t>(y)]);
      for (int32_t z : {x, y})
        if (smallest[static_cast<size_t>(z)] != m) smallest[static_cast<size_t>(z)] = m, changed = true;
    }
  }
  for (int32_t v = 0; v < 200; ++v) {
    EXPECT_EQ(a.find(v), b.find(v));
    EXPECT_EQ(a.find(v), a.find(smallest[static_cast<size_t>(v)]));
    EXPECT_LE(a.find(v), v);
  }
  EXPECT_FALSE(a.unite(pairs[0].first, pairs[0].second));  // already one set
}

TEST(VertexSimplices, EachRowListsTheSimplicesOfItsVertexInOrder) {
  // Two tetrahedra sharing the face (1, 2, 3); vertex 5 has none.
  const std::vector<std::array<int32_t, 4>> tets = {{0, 1, 2, 3}, {1, 2, 3, 4}};
  const VertexSimplices<4> vs(6, tets);
  const auto row = [&](int32_t v) {
    const auto s = vs.of(v);
    return std::vector<int32_t>(s.begin(), s.end());
  };
  EXPECT_EQ(row(0), (std::vector<int32_t>{0}));
  EXPECT_EQ(row(2), (std::vector<int32_t>{0, 1}));
  EXPECT_EQ(row(4), (std::vector<int32_t>{1}));
  EXPECT_TRUE(row(5).empty());
  EXPECT_EQ(vs.entries().size(), 8u);
  EXPECT_EQ(vs.start().size(), 7u);
}

TEST(AtomicFile, AFailedWriteLeavesNeitherTheFileNorItsTemporary) {
  TempDir dir;
  const auto target = dir / "sub" / "out.txt";
  EXPECT_THROW(write_atomically(target,
                                [](const std::filesystem::path& tmp) {
                                  std::ofstream(tmp) << "half";
                                  throw IoError("disk full");
                                }),
               IoError);
  EXPECT_FALSE(std::filesystem::exists(target));
  EXPECT_TRUE(std::filesystem::is_empty(dir / "sub"));  // the parent was made, nothing left in it
  write_atomically(target, [](const std::filesystem::path& tmp) { std::ofstream(tmp) << "whole"; });
  std::ifstream is(target);
  std::string s;
  is >> s;
  EXPECT_EQ(s, "whole");
  EXPECT_EQ(full_extension("a/b/CT.Nii.Gz"), ".nii.gz");
  EXPECT_EQ(full_extension("mesh.vtu"), ".vtu");
}

TEST(JsonSection, UnknownKeysAndWrongTypesAreRefusedNamingTheKeysPath) {
  const nlohmann::json j = {{"lattice_mm", 1.5}, {"graded", true}, {"levels", 3}, {"none", nullptr}};
  const JsonSection s(j, "mesh", {"lattice_mm", "graded", "levels", "none"});
  double h = 0;
  s.read("lattice_mm", h);
  EXPECT_EQ(h, 1.5);
  EXPECT_FALSE(s.number("none"));  // null: unset
  EXPECT_TRUE(s.boolean("graded", false));
  EXPECT_TRUE(s.boolean("absent", true));
  EXPECT_EQ(s.integer("levels", 0, 0, 8, "an integer 0-8"), 3);
  const auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] { JsonSection(j, "mesh", {"lattice_mm"}); }), "unknown recipe key 'mesh.graded'");
  EXPECT_EQ(message([&] { JsonSection(nlohmann::json::array(), "offset", {}); }),
            "recipe section 'offset' must be a JSON object");
  EXPECT_EQ(message([&] { (void)s.number("graded"); }), "recipe key 'mesh.graded' must be a number or null");
  EXPECT_EQ(message([&] { (void)s.boolean("lattice_mm", false); }),
            "recipe key 'mesh.lattice_mm' must be true or false");
  EXPECT_EQ(message([&] { (void)s.integer("lattice_mm", 0, 0, 8, "an integer 0-8"); }),
            "recipe key 'mesh.lattice_mm' must be an integer 0-8");
}
