find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(urdfdom REQUIRED)

add_library(keyshape_datasets
  AtomicFile.cpp
  Associate.cpp
  Camera.cpp
  Category.cpp
  Dataset.cpp
  DatasetIndex.cpp
  Error.cpp
  Image.cpp
  Import.cpp
  KeypointFile.cpp
  LabelMesh.cpp
  MarchingCubes.cpp
  Mesh.cpp
  Npz.cpp
  Pose.cpp
  FrameLabels.cpp
  Rasterizer.cpp
  Robot.cpp
  RobotScan.cpp
  Scan.cpp
  ShapeMetrics.cpp
  ScanSummary.cpp
  Text.cpp
  Yaml.cpp
  internal/ImageDecode.cpp
  internal/PlyRead.cpp
  internal/RedwoodImport.cpp
  internal/SevenScenesImport.cpp
  internal/TumImport.cpp
)
add_library(keyshape::datasets ALIAS keyshape_datasets)
keyshape_target_defaults(keyshape_datasets)
# Headers are included as "datasets/Camera.hpp": the include root is the repository root.
target_include_directories(keyshape_datasets PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/keyshape>)
target_link_libraries(keyshape_datasets
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE assimp::assimp nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG ZLIB::ZLIB urdfdom::urdfdom_model)
target_include_directories(keyshape_datasets SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
