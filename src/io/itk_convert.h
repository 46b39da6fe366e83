// Conversions between heartmesh::Image and itk::Image. Private: only .cpp files of the library
// include ITK.
#pragma once

#include <itkImage.h>

#include <algorithm>

#include "heartmesh/volume.h"

namespace heartmesh::itkconv {

template <class T>
using ItkImage = itk::Image<T, 3>;

inline Grid grid_of(const itk::ImageBase<3>* img) {
  Grid g;
  const auto size = img->GetLargestPossibleRegion().GetSize();
  for (int a = 0; a < 3; ++a) {
    g.size[static_cast<size_t>(a)] = static_cast<int64_t>(size[static_cast<unsigned>(a)]);
    g.spacing[a] = img->GetSpacing()[static_cast<unsigned>(a)];
    g.origin[a] = img->GetOrigin()[static_cast<unsigned>(a)];
    for (int c = 0; c < 3; ++c)
      g.direction(a, c) = img->GetDirection()(static_cast<unsigned>(a), static_cast<unsigned>(c));
  }
  return g;
}

template <class T>
void set_geometry(ItkImage<T>* img, const Grid& g) {
  typename ItkImage<T>::RegionType region;
  typename ItkImage<T>::SizeType size;
  typename ItkImage<T>::SpacingType spacing;
  typename ItkImage<T>::PointType origin;
  typename ItkImage<T>::DirectionType dir;
  for (unsigned a = 0; a < 3; ++a) {
    size[a] = static_cast<itk::SizeValueType>(g.size[a]);
    spacing[a] = g.spacing[static_cast<int>(a)];
    origin[a] = g.origin[static_cast<int>(a)];
    for (unsigned c = 0; c < 3; ++c) dir(a, c) = g.direction(static_cast<int>(a), static_cast<int>(c));
  }
  region.SetSize(size);
  img->SetRegions(region);
  img->SetSpacing(spacing);
  img->SetOrigin(origin);
  img->SetDirection(dir);
}

template <class T>
typename ItkImage<T>::Pointer to_itk(const Image<T>& v) {
  auto img = ItkImage<T>::New();
  set_geometry<T>(img.GetPointer(), v.grid);
  img->Allocate();
  std::copy(v.data.begin(), v.data.end(), img->GetBufferPointer());
  return img;
}

template <class T, class U>
Image<T> from_itk(const ItkImage<U>* img) {
  Image<T> v;
  v.grid = grid_of(img);
  v.data.resize(static_cast<size_t>(v.grid.voxel_count()));
  const U* p = img->GetBufferPointer();
  std::transform(p, p + v.data.size(), v.data.begin(), [](U x) { return static_cast<T>(x); });
  return v;
}

}  // namespace heartmesh::itkconv
