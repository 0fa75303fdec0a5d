add_library(keyshape_reconstruct
  MarchingCubes.cpp
  Raycast.cpp
  TsdfFile.cpp
  TsdfVolume.cpp
)
add_library(keyshape::reconstruct ALIAS keyshape_reconstruct)
keyshape_target_defaults(keyshape_reconstruct)
target_link_libraries(keyshape_reconstruct PUBLIC keyshape::datasets)
