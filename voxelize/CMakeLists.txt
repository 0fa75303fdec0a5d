find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)

# keyshape_voxelize_observe: the viewer-centred grid of a frame and its partial observation (OctoMap rays). The
# inference library links it alone, so a planner encodes a view exactly as training did without carrying the rest of
# voxelize (docs/architecture.md).
add_library(keyshape_voxelize_observe
  Grid.cpp
  Partial.cpp
)
add_library(keyshape::voxelize_observe ALIAS keyshape_voxelize_observe)
keyshape_target_defaults(keyshape_voxelize_observe)
target_link_libraries(keyshape_voxelize_observe
  PUBLIC keyshape::datasets
  PRIVATE ${OCTOMAP_LIBRARIES})
target_include_directories(keyshape_voxelize_observe SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

add_library(keyshape_voxelize
  Occupancy.cpp
  Voxelize.cpp
)
add_library(keyshape::voxelize ALIAS keyshape_voxelize)
keyshape_target_defaults(keyshape_voxelize)
target_link_libraries(keyshape_voxelize
  PUBLIC keyshape::datasets keyshape::voxelize_observe)
