find_package(Ceres REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(keyshape_reconstruct
  Calibrate.cpp
  Icp.cpp
  Integrate.cpp
  MarchingCubes.cpp
  PoseGraph.cpp
  Raycast.cpp
  Reconstruct.cpp
  TsdfFile.cpp
  TsdfVolume.cpp
)
add_library(keyshape::reconstruct ALIAS keyshape_reconstruct)
keyshape_target_defaults(keyshape_reconstruct)
target_link_libraries(keyshape_reconstruct
  PUBLIC keyshape::datasets
  PRIVATE Ceres::ceres nlohmann_json::nlohmann_json)
