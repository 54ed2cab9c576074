cmake_minimum_required(VERSION 3.25)
project(lbib VERSION 0.1.0 LANGUAGES C CXX)

# The ABI version is the SONAME. Bump it (and say so in CHANGELOG.md) on any
# incompatible change of include/lbib/; tests/capi/abi_check compares against
# the checked-in baseline.
set(LBIB_ABI_VERSION 1)

option(LBIB_WERROR "Treat warnings as errors" OFF)
option(LBIB_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LBIB_OPENMP "Use OpenMP threads inside the library" ON)
option(LBIB_BUILD_TESTS "Build the test suite" ON)
option(LBIB_BUILD_TOOLS "Build the CLI and benchmarks" ON)
option(LBIB_NATIVE "Compile for the build machine (-march=native)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
if(LBIB_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

add_library(lbib_warnings INTERFACE)
target_compile_options(lbib_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:C,CXX>:-Wall -Wextra -Wpedantic>
  $<$<AND:$<BOOL:${LBIB_WERROR}>,$<COMPILE_LANGUAGE:C,CXX>>:-Werror>
  # Without OpenMP the parallel loops run serially and their pragmas are ignored
  # on purpose (LBIB_OPENMP=OFF builds with warnings as errors too).
  $<$<AND:$<NOT:$<BOOL:${LBIB_OPENMP}>>,$<COMPILE_LANGUAGE:C,CXX>>:-Wno-unknown-pragmas>)

add_library(lbib_options INTERFACE)
if(LBIB_NATIVE)
  target_compile_options(lbib_options INTERFACE $<$<COMPILE_LANGUAGE:C,CXX>:-march=native>)
endif()
if(LBIB_SANITIZE)
  # The instrumentation makes GCC's maybe-uninitialized analysis report false
  # positives in the standard library (std::regex, std::function) at -O1.
  target_compile_options(lbib_options INTERFACE
    $<$<COMPILE_LANGUAGE:C,CXX>:-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer>
    $<$<COMPILE_LANGUAGE:C,CXX>:-Wno-maybe-uninitialized>)
  target_link_options(lbib_options INTERFACE -fsanitize=address,undefined)
endif()

if(LBIB_BUILD_TESTS)
  enable_testing()  # before tools/, which registers tests of its own
endif()
add_subdirectory(lib)
if(LBIB_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(LBIB_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# ---- install: headers, library, CMake package, pkg-config --------------------
install(DIRECTORY include/lbib DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Fortran module as source (.mod files are compiler-specific); Python package.
install(FILES bindings/fortran/lbib.f90 DESTINATION ${CMAKE_INSTALL_DATADIR}/lbib/fortran)
install(DIRECTORY bindings/python/lbib DESTINATION ${CMAKE_INSTALL_DATADIR}/lbib/python
        PATTERN __pycache__ EXCLUDE)
install(TARGETS lbib EXPORT lbibTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT lbibTargets NAMESPACE lbib:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lbib)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/lbibConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/lbibConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lbib
  PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lbibConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lbibConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/lbibConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lbib)
# Relocatable: the prefix is found from the .pc file's own location.
file(RELATIVE_PATH LBIB_PC_PREFIX_REL "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(cmake/lbib.pc.in ${CMAKE_CURRENT_BINARY_DIR}/lbib.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lbib.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
