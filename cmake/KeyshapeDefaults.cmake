# keyshape_target_defaults(target): the C++ standard and warnings every keyshape target shares.
function(keyshape_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    # Config structs carry in-class defaults and are filled with designated initializers ({.format = "tum"}):
    # the members left out are meant to keep their defaults.
    -Wno-missing-field-initializers)
  # GCC 12 reports a false -Wrestrict inside std::string's operator+ at -O2 (GCC bug 105651).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  # Under sanitizer instrumentation GCC 12 reports -Wmaybe-uninitialized inside std::regex and std::function, in code
  # it does not warn about otherwise (seen in the asan build; GCC's manual warns of such false positives).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT KEYSHAPE_SANITIZE STREQUAL "")
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
  if(KEYSHAPE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
