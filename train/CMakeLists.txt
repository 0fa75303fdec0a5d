find_package(Torch REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# LibTorch is seen by train/ (and infer/) only: Train.hpp includes none of it.
add_library(keyshape_train
  Distributed.cpp
  Loader.cpp
  Network.cpp
  Train.cpp
)
add_library(keyshape::train ALIAS keyshape_train)
keyshape_target_defaults(keyshape_train)
target_link_libraries(keyshape_train
  PUBLIC keyshape::datasets
  PRIVATE nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
# LibTorch's headers warn under -Wpedantic -Wshadow: include them as system headers.
target_include_directories(keyshape_train SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_compile_definitions(keyshape_train PRIVATE KEYSHAPE_VERSION="${PROJECT_VERSION}")
