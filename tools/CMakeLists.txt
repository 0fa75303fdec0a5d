find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(keyshape
  main.cpp
  cli/Progress.cpp
  cli/mesh.cpp
  cli/scan.cpp
)
keyshape_target_defaults(keyshape)
target_link_libraries(keyshape PRIVATE keyshape::datasets CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS keyshape RUNTIME DESTINATION bin)
