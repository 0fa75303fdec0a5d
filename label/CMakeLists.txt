find_package(nlohmann_json 3 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search segmentation sample_consensus)
find_package(CGAL REQUIRED)

# cv::FileStorage (YAML keypoint files) comes with OpenCV core, which keyshape::datasets links publicly.
add_library(keyshape_label
  Close.cpp
  KeypointFile.cpp
  Keypoints.cpp
  Label.cpp
  Masks.cpp
  Segment.cpp
)
add_library(keyshape::label ALIAS keyshape_label)
keyshape_target_defaults(keyshape_label)
target_link_libraries(keyshape_label
  PUBLIC keyshape::datasets
  PRIVATE keyshape::reconstruct nlohmann_json::nlohmann_json CGAL::CGAL ${PCL_LIBRARIES})
target_include_directories(keyshape_label SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(keyshape_label PRIVATE ${PCL_DEFINITIONS})
