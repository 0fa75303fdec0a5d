# libFuzzer targets, one per reader (cmake --preset fuzz; tools/fuzz runs them). Each links only what its reader needs.
find_package(nlohmann_json 3 REQUIRED)

set(KEYSHAPE_FUZZ_TARGETS)
# keyshape_add_fuzzer(name sources... LIBS libs...)
function(keyshape_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp Harness.cpp ${ARG_UNPARSED_ARGUMENTS})
  keyshape_target_defaults(fuzz_${name})
  target_compile_definitions(fuzz_${name} PRIVATE KEYSHAPE_FUZZ_MAIN)
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(KEYSHAPE_FUZZ_TARGETS ${KEYSHAPE_FUZZ_TARGETS} fuzz_${name} PARENT_SCOPE)
endfunction()

keyshape_add_fuzzer(scan_json LIBS keyshape::datasets)
keyshape_add_fuzzer(poses LIBS keyshape::datasets)
keyshape_add_fuzzer(import_plan LIBS keyshape::datasets)
keyshape_add_fuzzer(image LIBS keyshape::datasets)
keyshape_add_fuzzer(mesh LIBS keyshape::datasets)
keyshape_add_fuzzer(dataset_json LIBS keyshape::datasets)
keyshape_add_fuzzer(sample_file LIBS keyshape::datasets)
keyshape_add_fuzzer(frame_labels LIBS keyshape::datasets)
keyshape_add_fuzzer(robot_files LIBS keyshape::datasets)
keyshape_add_fuzzer(tsdf LIBS keyshape::reconstruct)
# The metadata and keypoint-file readers are built from their own sources: their libraries pull LibTorch and PCL.
keyshape_add_fuzzer(model_metadata ${PROJECT_SOURCE_DIR}/infer/ModelInfo.cpp
  LIBS keyshape::datasets nlohmann_json::nlohmann_json)
keyshape_add_fuzzer(keypoint_file ${PROJECT_SOURCE_DIR}/label/KeypointFile.cpp
  LIBS keyshape::datasets nlohmann_json::nlohmann_json)
# The scene reader alone: the planning library pulls LibTorch through infer.
find_package(sdformat12 REQUIRED)
keyshape_add_fuzzer(scene ${PROJECT_SOURCE_DIR}/tools/plan/Scene.cpp LIBS keyshape::datasets sdformat12::sdformat12)
add_custom_target(fuzzers DEPENDS ${KEYSHAPE_FUZZ_TARGETS})
