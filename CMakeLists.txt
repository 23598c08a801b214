cmake_minimum_required(VERSION 3.18)
project(liggghts_intruder VERSION 0.1.0 LANGUAGES C CXX)

# ---------------------------------------------------------------------------
# An extension package for Debian's prebuilt LIGGGHTS 3.8.0 (libliggghts-dev).
# Builds
#   libintruder_styles.so  our styles + the one translation unit that registers them
#   liggghts-intruder      the stock LIGGGHTS main with the styles registered
# ---------------------------------------------------------------------------

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

find_package(MPI REQUIRED COMPONENTS C)

find_path(LIGGGHTS_INCLUDE_DIR lammps.h PATH_SUFFIXES liggghts
          HINTS /usr/include REQUIRED)
find_library(LIGGGHTS_LIBRARY NAMES liggghts REQUIRED)
message(STATUS "LIGGGHTS headers: ${LIGGGHTS_INCLUDE_DIR}")
message(STATUS "LIGGGHTS library: ${LIGGGHTS_LIBRARY}")

# The headers must be read exactly as Debian compiled the library:
#  - OMPI_SKIP_MPICXX keeps OpenMPI's deprecated C++ bindings out;
#  - SUPERQUADRIC_ACTIVE_FLAG / NONSPHERICAL_ACTIVE_FLAG change struct layouts
#    against the Debian build, so they must never be defined here.
add_library(liggghts::liggghts INTERFACE IMPORTED)
target_include_directories(liggghts::liggghts SYSTEM INTERFACE ${LIGGGHTS_INCLUDE_DIR})
target_link_libraries(liggghts::liggghts INTERFACE ${LIGGGHTS_LIBRARY} MPI::MPI_C)
target_compile_definitions(liggghts::liggghts INTERFACE OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)

# Pure physics / algorithms: no LIGGGHTS types, unit-tested directly.
add_library(intruder_core STATIC
  common/parse.cpp
  fix_virtual_spring/virtual_spring_core.cpp)
target_include_directories(intruder_core PUBLIC common fix_virtual_spring)
target_compile_options(intruder_core PRIVATE -Wall -Wextra)

# LIGGGHTS styles (thin adapters around the core) and their registration.
add_library(intruder_styles SHARED
  common/style_registry.cpp
  fix_virtual_spring/fix_virtual_spring.cpp)
target_include_directories(intruder_styles PUBLIC common fix_virtual_spring)
target_link_libraries(intruder_styles PUBLIC intruder_core liggghts::liggghts)
target_compile_options(intruder_styles PRIVATE -Wall)

add_executable(liggghts-intruder common/main.cpp)
target_link_libraries(liggghts-intruder PRIVATE intruder_styles)
set_target_properties(liggghts-intruder PROPERTIES
  BUILD_RPATH "${CMAKE_BINARY_DIR}"
  INSTALL_RPATH "${CMAKE_INSTALL_PREFIX}/lib")

include(GNUInstallDirs)
install(TARGETS liggghts-intruder intruder_styles
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

option(INTRUDER_BUILD_TESTS "Build the GoogleTest suite" ON)
if(INTRUDER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests/cpp)
endif()
