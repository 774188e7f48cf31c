# safehri C++ demo: cmake -S cpp-demo -B build/cpp-demo && cmake --build build/cpp-demo
# Links libsafehri.so from the crate's target/release (built here with cargo unless
# SAFEHRI_BUILD_RUST is OFF, e.g. when the library was built beforehand).
cmake_minimum_required(VERSION 3.16)
project(safehri_demo LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

get_filename_component(SAFEHRI_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(SAFEHRI_LIB_DIR "${SAFEHRI_ROOT}/target/release" CACHE PATH "Directory holding libsafehri.so")
option(SAFEHRI_BUILD_RUST "Build libsafehri with cargo before the demo" ON)
option(SAFEHRI_WERROR "Treat compiler warnings as errors" ON)

set(SAFEHRI_LIB "${SAFEHRI_LIB_DIR}/libsafehri.so")
if(SAFEHRI_BUILD_RUST)
  find_program(CARGO cargo REQUIRED)
  add_custom_target(safehri_rust
    COMMAND "${CARGO}" build --release --lib --manifest-path "${SAFEHRI_ROOT}/Cargo.toml" -p safehri
    BYPRODUCTS "${SAFEHRI_LIB}"
    WORKING_DIRECTORY "${SAFEHRI_ROOT}"
    COMMENT "cargo build --release --lib (libsafehri.so)"
    USES_TERMINAL)
endif()

add_library(safehri SHARED IMPORTED)
set_target_properties(safehri PROPERTIES
  IMPORTED_LOCATION "${SAFEHRI_LIB}"
  IMPORTED_NO_SONAME TRUE
  INTERFACE_INCLUDE_DIRECTORIES "${SAFEHRI_ROOT}/include")

add_executable(safehri_demo main.cpp)
target_link_libraries(safehri_demo PRIVATE safehri)
target_compile_options(safehri_demo PRIVATE -Wall -Wextra -pedantic)
if(SAFEHRI_WERROR)
  target_compile_options(safehri_demo PRIVATE -Werror)
endif()
# Find libsafehri.so where it was built, without LD_LIBRARY_PATH.
set_target_properties(safehri_demo PROPERTIES BUILD_RPATH "${SAFEHRI_LIB_DIR}")
if(SAFEHRI_BUILD_RUST)
  add_dependencies(safehri_demo safehri_rust)
endif()
