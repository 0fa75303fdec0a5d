find_package(GTest REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
include(GoogleTest)

# Tests that read ../shared/data skip (GTEST_SKIP) when it is absent, as in a user's fresh clone.
set(KEYSHAPE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Real test material (optional)")

# keyshape_add_test(name sources... LIBS libs...)
# COST: ctest starts costly tests first (with no timing history, as on a fresh CI clone), so that the long end-to-end
# tests run beside the many short ones instead of after them (under ASan the demo test alone takes some 20 minutes).
function(keyshape_add_test name)
  cmake_parse_arguments(ARG "" "COST" "LIBS" ${ARGN})
  if(NOT ARG_COST)
    set(ARG_COST 0)
  endif()
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  keyshape_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    KEYSHAPE_SHARED_DATA="${KEYSHAPE_SHARED_DATA}"
    KEYSHAPE_BINARY="$<TARGET_FILE:keyshape>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES COST ${ARG_COST})
endfunction()

keyshape_add_test(test_datasets
  datasets/test_camera.cpp
  datasets/test_pose.cpp
  datasets/test_mesh.cpp
  datasets/test_scan.cpp
  datasets/test_json.cpp
  datasets/test_image.cpp
  datasets/test_import.cpp
  datasets/test_rasterizer.cpp
  datasets/test_marching_cubes.cpp
  datasets/test_shape_metrics.cpp
  datasets/test_robot.cpp
  datasets/test_robot_scan.cpp
  common/Fixtures.cpp
  LIBS keyshape::datasets)
add_dependencies(test_datasets keyshape)

keyshape_add_test(test_cli
  tools/test_cli.cpp
  ../tools/cli/Cli.cpp
  common/Fixtures.cpp
  LIBS keyshape::datasets keyshape::label keyshape::reconstruct nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli PRIVATE KEYSHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_cli keyshape)

find_package(CGAL REQUIRED)
keyshape_add_test(test_sim
  tools/test_mug.cpp
  tools/test_shoe.cpp
  tools/test_noise.cpp
  tools/test_simulate.cpp
  common/Fixtures.cpp
  common/MeshChecks.cpp
  LIBS keyshape::sim CGAL::CGAL)
add_dependencies(test_sim keyshape)

keyshape_add_test(test_reconstruct
  reconstruct/test_tsdf.cpp
  reconstruct/test_reconstruct.cpp
  reconstruct/test_calibrate.cpp
  common/Fixtures.cpp
  common/SurfaceDistance.cpp
  LIBS keyshape::reconstruct keyshape::sim nlohmann_json::nlohmann_json)

keyshape_add_test(test_label
  label/test_close.cpp
  label/test_keypoints.cpp
  label/test_label.cpp
  common/Fixtures.cpp
  common/SurfaceDistance.cpp
  LIBS keyshape::label keyshape::reconstruct keyshape::sim nlohmann_json::nlohmann_json)
add_dependencies(test_label keyshape)

keyshape_add_test(test_voxelize
  voxelize/test_voxelize.cpp
  voxelize/test_dataset_build.cpp
  common/Fixtures.cpp
  common/SurfaceDistance.cpp
  LIBS keyshape::pipeline keyshape::voxelize keyshape::label keyshape::reconstruct keyshape::sim
       nlohmann_json::nlohmann_json)
add_dependencies(test_voxelize keyshape)

find_package(Torch REQUIRED)
keyshape_add_test(test_train
  train/test_train.cpp
  train/test_distributed.cpp
  common/Fixtures.cpp
  common/SyntheticDataset.cpp
  COST 60
  LIBS keyshape::train keyshape::voxelize ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
target_include_directories(test_train SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
# The TSan run (tools/sanitize tsan) builds test_train for its loader tests alone, which start no binary.
if(NOT KEYSHAPE_SANITIZE STREQUAL "thread")
  add_dependencies(test_train keyshape)
endif()

keyshape_add_test(test_infer
  infer/test_infer.cpp
  common/Fixtures.cpp
  common/SyntheticDataset.cpp
  COST 50
  LIBS keyshape::infer keyshape::eval keyshape::train keyshape::voxelize keyshape::label keyshape::reconstruct keyshape::sim
    keyshape::report nlohmann_json::nlohmann_json)
target_compile_definitions(test_infer PRIVATE KEYSHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KEYSHAPE_BUILD_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_infer keyshape)

keyshape_add_test(test_plan
  tools/test_plan.cpp
  common/Fixtures.cpp
  COST 20
  LIBS keyshape::plan keyshape::eval keyshape::sim)

keyshape_add_test(test_report
  tools/test_report.cpp
  common/Fixtures.cpp
  common/SyntheticDataset.cpp
  COST 100
  LIBS keyshape::report keyshape::sim keyshape::voxelize nlohmann_json::nlohmann_json)
add_dependencies(test_report keyshape)

# The fuzz targets' bodies, replayed over their seed corpus and every input a fuzzer once found (tests/fuzz/): in
# every build, so a reader that regresses on a known input fails here, sanitized or not.
keyshape_add_test(test_fuzz_corpus
  fuzz/test_fuzz_corpus.cpp
  fuzz/Harness.cpp
  fuzz/fuzz_scan_json.cpp
  fuzz/fuzz_poses.cpp
  fuzz/fuzz_import_plan.cpp
  fuzz/fuzz_image.cpp
  fuzz/fuzz_mesh.cpp
  fuzz/fuzz_dataset_json.cpp
  fuzz/fuzz_robot_files.cpp
  fuzz/fuzz_sample_file.cpp
  fuzz/fuzz_frame_labels.cpp
  fuzz/fuzz_tsdf.cpp
  fuzz/fuzz_model_metadata.cpp
  fuzz/fuzz_keypoint_file.cpp
  fuzz/fuzz_scene.cpp
  ${PROJECT_SOURCE_DIR}/infer/ModelInfo.cpp
  LIBS keyshape::reconstruct keyshape::label keyshape::plan nlohmann_json::nlohmann_json)
target_compile_definitions(test_fuzz_corpus PRIVATE KEYSHAPE_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz")

# The map's test (docs/architecture.md): every library and the binary, with their sources and direct links, as
# CMake sees them, into one file the test compares with the map's table and with the sources' #include lines.
# Every folder of the build but tests/, found by walking the folders CMake adds, so a new library cannot hide.
function(keyshape_collect_folders dir out)
  set(folders ${dir})
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    if(NOT sub MATCHES "^${PROJECT_SOURCE_DIR}/tests")
      keyshape_collect_folders(${sub} sub_folders)
      list(APPEND folders ${sub_folders})
    endif()
  endforeach()
  set(${out} ${folders} PARENT_SCOPE)
endfunction()
keyshape_collect_folders(${PROJECT_SOURCE_DIR} keyshape_map_folders)
set(keyshape_map_lines "")
foreach(dir ${keyshape_map_folders})
  get_property(dir_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(target ${dir_targets})
    get_target_property(type ${target} TYPE)
    if(type MATCHES "_LIBRARY$" OR target STREQUAL "keyshape")
      get_target_property(source_dir ${target} SOURCE_DIR)
      get_target_property(sources ${target} SOURCES)
      get_target_property(links ${target} LINK_LIBRARIES)
      if(NOT links)
        set(links "")
      endif()
      string(APPEND keyshape_map_lines "${target}\t${type}\t${source_dir}\t${sources}\t${links}\n")
    endif()
  endforeach()
endforeach()
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/architecture_targets.txt CONTENT "${keyshape_map_lines}")
keyshape_add_test(test_architecture tools/test_architecture.cpp)
target_compile_definitions(test_architecture PRIVATE KEYSHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KEYSHAPE_TARGETS_FILE="${PROJECT_BINARY_DIR}/architecture_targets.txt")
