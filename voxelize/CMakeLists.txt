find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)

add_library(keyshape_voxelize
  Grid.cpp
  Occupancy.cpp
  Partial.cpp
  Voxelize.cpp
)
add_library(keyshape::voxelize ALIAS keyshape_voxelize)
keyshape_target_defaults(keyshape_voxelize)
target_link_libraries(keyshape_voxelize
  PUBLIC keyshape::datasets
  PRIVATE nlohmann_json::nlohmann_json ${OCTOMAP_LIBRARIES})
target_include_directories(keyshape_voxelize SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
