find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# keyshape_sim: the scanner simulator (categories, scenes, trajectories, sensor noise, truth).
add_library(keyshape_sim
  sim/MeshObject.cpp
  sim/Arm.cpp
  sim/Mug.cpp
  sim/Scene.cpp
  sim/SensorNoise.cpp
  sim/Sheet.cpp
  sim/Shoe.cpp
  sim/Simulate.cpp
  sim/Trajectory.cpp
  sim/Truth.cpp
)
add_library(keyshape::sim ALIAS keyshape_sim)
keyshape_target_defaults(keyshape_sim)
target_link_libraries(keyshape_sim PUBLIC keyshape::datasets nlohmann_json::nlohmann_json)

# keyshape_plan: the planning side. kPAM-SC placements for the IIWA from a bundle: scenes read with libsdformat, the
# action with Ceres, the grasp, IK and RRT-Connect, collision checks with FCL. Reads bundles with keyshape_infer's
# reader; never links the trainer.
find_package(sdformat12 REQUIRED)
find_package(fcl REQUIRED)
find_package(Ceres REQUIRED)
add_library(keyshape_plan plan/Scene.cpp plan/Collision.cpp plan/Arm.cpp plan/Action.cpp plan/Motion.cpp plan/Plan.cpp)
add_library(keyshape::plan ALIAS keyshape_plan)
keyshape_target_defaults(keyshape_plan)
target_link_libraries(keyshape_plan PUBLIC keyshape::datasets fcl
  PRIVATE keyshape::infer sdformat12::sdformat12 Ceres::ceres nlohmann_json::nlohmann_json)

# keyshape_pipeline: the stages chained over many scans (dataset build).
add_library(keyshape_pipeline pipeline/Build.cpp)
add_library(keyshape::pipeline ALIAS keyshape_pipeline)
keyshape_target_defaults(keyshape_pipeline)
target_link_libraries(keyshape_pipeline PUBLIC keyshape::reconstruct keyshape::label keyshape::voxelize)

# keyshape_eval: the completer against the baselines on a dataset, and the safety experiment. Not part of the
# planner's library (keyshape_infer): the CLI, the demo and the tests link it.
find_package(CGAL REQUIRED)
add_library(keyshape_eval eval/Eval.cpp eval/Seen.cpp)
add_library(keyshape::eval ALIAS keyshape_eval)
keyshape_target_defaults(keyshape_eval)
target_link_libraries(keyshape_eval PUBLIC keyshape::datasets keyshape::infer
  PRIVATE keyshape::voxelize keyshape::sim keyshape::plan nlohmann_json::nlohmann_json CGAL::CGAL)

# keyshape_report: pictures (figures, contact sheets, training curves) and the end-to-end demo.
add_library(keyshape_report report/Figures.cpp report/Demo.cpp report/Inspect.cpp report/PlanFigure.cpp report/Serve.cpp)
add_library(keyshape::report ALIAS keyshape_report)
keyshape_target_defaults(keyshape_report)

# The browser viewer's page and three.js, vendored into build/web by npm at build time (the lock file pins it); the
# server finds them there, or in share/keyshape/web when installed. No CDN at run time.
set(KEYSHAPE_WEB_DIR ${PROJECT_BINARY_DIR}/web)
set(web_source ${CMAKE_CURRENT_SOURCE_DIR}/report/web)
find_program(KEYSHAPE_NPM npm)
if(KEYSHAPE_NPM)
  add_custom_command(OUTPUT ${KEYSHAPE_WEB_DIR}/node_modules/three/build/three.module.js
    COMMAND ${CMAKE_COMMAND} -E make_directory ${KEYSHAPE_WEB_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy ${web_source}/package.json ${web_source}/package-lock.json ${KEYSHAPE_WEB_DIR}
    COMMAND ${KEYSHAPE_NPM} ci --no-audit --no-fund --silent
    COMMAND ${CMAKE_COMMAND} -E touch ${KEYSHAPE_WEB_DIR}/node_modules/three/build/three.module.js
    WORKING_DIRECTORY ${KEYSHAPE_WEB_DIR}
    DEPENDS ${web_source}/package.json ${web_source}/package-lock.json
    COMMENT "npm: vendoring three.js for the viewer")
  set(web_three ${KEYSHAPE_WEB_DIR}/node_modules/three/build/three.module.js)
else()
  message(WARNING "npm not found: keyshape inspect --serve will have no three.js (tools/setup installs npm)")
endif()
add_custom_command(OUTPUT ${KEYSHAPE_WEB_DIR}/index.html
  COMMAND ${CMAKE_COMMAND} -E copy ${web_source}/index.html ${KEYSHAPE_WEB_DIR}/index.html
  DEPENDS ${web_source}/index.html)
add_custom_target(keyshape_web ALL DEPENDS ${KEYSHAPE_WEB_DIR}/index.html ${web_three})
add_dependencies(keyshape_report keyshape_web)
target_compile_definitions(keyshape_report PRIVATE KEYSHAPE_WEB_DIR="${KEYSHAPE_WEB_DIR}")
install(FILES ${KEYSHAPE_WEB_DIR}/index.html DESTINATION share/keyshape/web)
set(three ${KEYSHAPE_WEB_DIR}/node_modules/three)
install(FILES ${three}/build/three.module.js ${three}/build/three.core.js ${three}/LICENSE
  DESTINATION share/keyshape/web/node_modules/three/build OPTIONAL)
install(FILES ${three}/examples/jsm/loaders/PLYLoader.js DESTINATION share/keyshape/web/node_modules/three/examples/jsm/loaders
  OPTIONAL)
install(FILES ${three}/examples/jsm/controls/OrbitControls.js
  DESTINATION share/keyshape/web/node_modules/three/examples/jsm/controls OPTIONAL)
target_link_libraries(keyshape_report PUBLIC keyshape::datasets keyshape::train keyshape::plan
  PRIVATE keyshape::sim keyshape::pipeline keyshape::infer keyshape::eval nlohmann_json::nlohmann_json)

add_executable(keyshape
  main.cpp
  cli/demo.cpp
  cli/inspect.cpp
  cli/Cli.cpp
  cli/dataset.cpp
  cli/label.cpp
  cli/mesh.cpp
  cli/calibrate.cpp
  cli/reconstruct.cpp
  cli/scan.cpp
  cli/simulate.cpp
  cli/train.cpp
  cli/infer.cpp
  cli/eval.cpp
  cli/plan.cpp
  cli/voxelize.cpp
)
keyshape_target_defaults(keyshape)
target_link_libraries(keyshape PRIVATE keyshape::datasets keyshape::reconstruct keyshape::label keyshape::voxelize keyshape::pipeline keyshape::sim keyshape::train keyshape::infer keyshape::plan keyshape::eval keyshape::report CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS keyshape RUNTIME DESTINATION bin)

# Benchmarks (tools/bench/): measurements, never gates; run by hand, figures go to the issue notes.
option(KEYSHAPE_BUILD_BENCHMARKS "Build the Google Benchmark programs in tools/bench" ON)
if(KEYSHAPE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bench_render bench/bench_render.cpp)
  keyshape_target_defaults(bench_render)
  target_link_libraries(bench_render PRIVATE keyshape::sim benchmark::benchmark)
  add_executable(bench_tsdf bench/bench_tsdf.cpp)
  keyshape_target_defaults(bench_tsdf)
  target_link_libraries(bench_tsdf PRIVATE keyshape::reconstruct)
  add_executable(bench_voxelize bench/bench_voxelize.cpp)
  keyshape_target_defaults(bench_voxelize)
  target_link_libraries(bench_voxelize PRIVATE keyshape::voxelize)
  add_executable(voxelize_vs_truth bench/voxelize_vs_truth.cpp)
  keyshape_target_defaults(voxelize_vs_truth)
  target_link_libraries(voxelize_vs_truth PRIVATE keyshape::voxelize)
  find_package(Torch REQUIRED)
  add_executable(bench_train bench/bench_train.cpp)
  keyshape_target_defaults(bench_train)
  target_link_libraries(bench_train PRIVATE keyshape::train ${TORCH_LIBRARIES})
  target_include_directories(bench_train SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_include_directories(bench_train PRIVATE ${PROJECT_SOURCE_DIR})
  add_executable(synthetic_dataset bench/synthetic_dataset.cpp ${PROJECT_SOURCE_DIR}/tests/common/SyntheticDataset.cpp)
  keyshape_target_defaults(synthetic_dataset)
  target_link_libraries(synthetic_dataset PRIVATE keyshape::voxelize)
  target_include_directories(synthetic_dataset PRIVATE ${PROJECT_SOURCE_DIR})
  add_executable(completion_ceiling bench/completion_ceiling.cpp)
  keyshape_target_defaults(completion_ceiling)
  target_link_libraries(completion_ceiling PRIVATE keyshape::report keyshape::sim keyshape::voxelize CGAL::CGAL)
  add_executable(bench_metrics bench/bench_metrics.cpp)
  keyshape_target_defaults(bench_metrics)
  target_link_libraries(bench_metrics PRIVATE keyshape::datasets)
  add_executable(bench_infer bench/bench_infer.cpp)
  keyshape_target_defaults(bench_infer)
  target_link_libraries(bench_infer PRIVATE keyshape::infer keyshape::datasets)
  set_target_properties(bench_render bench_tsdf bench_voxelize voxelize_vs_truth completion_ceiling bench_train bench_infer
                      bench_metrics synthetic_dataset PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endif()
