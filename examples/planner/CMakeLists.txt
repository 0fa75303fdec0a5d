# A planner-side program that links the installed keyshape package, outside keyshape's build tree:
#   cmake --install build --prefix /opt/keyshape
#   cmake -S examples/planner -B /tmp/planner -DCMAKE_PREFIX_PATH=/opt/keyshape && cmake --build /tmp/planner
cmake_minimum_required(VERSION 3.22)
project(keyshape_planner_example CXX)
find_package(keyshape REQUIRED)
add_executable(perceive_object main.cpp)
target_compile_features(perceive_object PRIVATE cxx_std_20)
target_link_libraries(perceive_object PRIVATE keyshape::infer)
