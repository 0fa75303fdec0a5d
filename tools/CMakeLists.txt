find_package(CLI11 REQUIRED)

add_executable(keyshape
  main.cpp
  cli/Progress.cpp
  cli/scan.cpp
)
keyshape_target_defaults(keyshape)
target_link_libraries(keyshape PRIVATE keyshape::datasets CLI11::CLI11)
install(TARGETS keyshape RUNTIME DESTINATION bin)
