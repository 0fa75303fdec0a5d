find_package(nlohmann_json 3 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search segmentation sample_consensus)
find_package(CGAL REQUIRED)

# keyshape_label_segment: the table plane and the objects on it (PCL), for a scan and for one frame. The inference
# library links it alone, so a planner carries PCL's segmentation but not the rest of label (docs/architecture.md).
add_library(keyshape_label_segment
  Segment.cpp
  Plane.hpp
)
add_library(keyshape::label_segment ALIAS keyshape_label_segment)
keyshape_target_defaults(keyshape_label_segment)
target_link_libraries(keyshape_label_segment
  PUBLIC keyshape::datasets
  PRIVATE nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(keyshape_label_segment SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(keyshape_label_segment PRIVATE ${PCL_DEFINITIONS})

add_library(keyshape_label
  Close.cpp
  DepthFit.cpp
  FreeSpace.cpp
  Keypoints.cpp
  ModelFit.cpp
  Label.cpp
  Masks.cpp
)
add_library(keyshape::label ALIAS keyshape_label)
keyshape_target_defaults(keyshape_label)
target_link_libraries(keyshape_label
  PUBLIC keyshape::datasets keyshape::label_segment
  PRIVATE keyshape::reconstruct nlohmann_json::nlohmann_json CGAL::CGAL)
