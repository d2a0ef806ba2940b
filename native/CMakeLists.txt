# The library: one source file per pipeline stage, picked up by glob so a new stage needs no edit here.
file(GLOB_RECURSE MEND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mend STATIC ${MEND_SOURCES})
target_include_directories(mend PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(mend PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(mend PUBLIC Eigen3::Eigen TBB::tbb OpenVDB::openvdb)
target_compile_options(mend PRIVATE -Wall -Wextra)

# Command-line tool: build/bin/mend
file(GLOB MEND_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(mend_cli ${MEND_CLI_SOURCES})
set_target_properties(mend_cli PROPERTIES OUTPUT_NAME mend)
target_link_libraries(mend_cli PRIVATE mend)

if(MEND_BUILD_PYTHON)
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB MEND_BIND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
  pybind11_add_module(_native ${MEND_BIND_SOURCES})
  target_link_libraries(_native PRIVATE mend)
  # Export only PyInit__native: otherwise OpenVDB's template statics bind to the module's
  # copies and openvdb::initialize() crashes in plain Python.
  target_link_options(_native PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/python/exports.map)
  set_target_properties(_native PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_SOURCE_DIR}/addon/mend
    LIBRARY_OUTPUT_DIRECTORY_RELEASE ${PROJECT_SOURCE_DIR}/addon/mend
    LIBRARY_OUTPUT_DIRECTORY_DEBUG ${PROJECT_SOURCE_DIR}/addon/mend
    LIBRARY_OUTPUT_DIRECTORY_RELWITHDEBINFO ${PROJECT_SOURCE_DIR}/addon/mend
    LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/exports.map)
endif()

# Benchmark driver: build/bin/mend_bench (cases run in separate processes by bench/run.py,
# so each reports its own peak memory).
file(GLOB MEND_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
add_executable(mend_bench ${MEND_BENCH_SOURCES})
target_link_libraries(mend_bench PRIVATE mend)
