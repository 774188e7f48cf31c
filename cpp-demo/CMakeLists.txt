# safehri C++ demo, built against an installed safehri (cargo xtask install --prefix DIR):
#   cmake -S cpp-demo -B build/cpp-demo -DCMAKE_PREFIX_PATH=DIR && cmake --build build/cpp-demo
# find_package(safehri) reads DIR/lib/cmake/safehri/safehriConfig.cmake, which defines the
# imported target safehri::safehri (libsafehri.so.0 and include/).
cmake_minimum_required(VERSION 3.16)
project(safehri_demo LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
option(SAFEHRI_WERROR "Treat compiler warnings as errors" ON)

find_package(safehri 0.2 REQUIRED CONFIG)
message(STATUS "safehri ${safehri_VERSION} from ${safehri_DIR}")

add_executable(safehri_demo main.cpp)
target_link_libraries(safehri_demo PRIVATE safehri::safehri)
target_compile_options(safehri_demo PRIVATE -Wall -Wextra -pedantic)
if(SAFEHRI_WERROR)
  target_compile_options(safehri_demo PRIVATE -Werror)
endif()
# CMake gives the build tree's executable an RPATH to the imported library's directory, so
# it finds libsafehri.so.0 under a non-system prefix without LD_LIBRARY_PATH.
