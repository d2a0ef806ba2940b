cmake_minimum_required(VERSION 3.25)
project(mend VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MEND_BUILD_TESTS "Build the GoogleTest unit tests" ON)
option(MEND_BUILD_PYTHON "Build the pybind11 module mend._native into addon/mend" ON)
option(MEND_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MEND_BUILD_FUZZERS "Build the libFuzzer targets bin/fuzz_ply and bin/fuzz_pipeline (clang only; scripts/fuzz.sh)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(MEND_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer targets (scripts/fuzz.sh): the whole library is instrumented for coverage and built
# with ASan + UBSan; only the fuzz executables link libFuzzer's main.
if(MEND_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MEND_BUILD_FUZZERS needs clang (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # alignment stays recoverable so tests/fuzz_corpus/ubsan.supp can silence TBB's
  # concurrent_hash_map, which downcasts its tagged sentinel pointer (0x3) inside OpenVDB.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -fsanitize-recover=alignment)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(OpenVDB REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)

add_subdirectory(native)

# The wheel of the native module (pyproject.toml, scikit-build-core sets SKBUILD): the module as
# mend_native/_native, installed by the "wheel" component only.
if(SKBUILD AND MEND_BUILD_PYTHON)
  install(TARGETS _native LIBRARY DESTINATION mend_native COMPONENT wheel)
  install(FILES packaging/mend_native/__init__.py DESTINATION mend_native COMPONENT wheel)
endif()

if(MEND_BUILD_FUZZERS)
  foreach(fuzzer fuzz_ply fuzz_pipeline)
    add_executable(${fuzzer} ${CMAKE_CURRENT_SOURCE_DIR}/native/fuzz/${fuzzer}.cpp)
    target_link_libraries(${fuzzer} PRIVATE mend)
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

if(MEND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
