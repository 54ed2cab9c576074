# Benchmarks: programs that print what they measured and against what. None is a timed test.
add_executable(lbib_bench_fluid bench_fluid.cpp)
target_link_libraries(lbib_bench_fluid PRIVATE lbib lbib_warnings lbib_options)
if(LBIB_OPENMP)
  target_link_libraries(lbib_bench_fluid PRIVATE OpenMP::OpenMP_CXX)
endif()
# The fluid benchmark drives lib/fluid directly (kernel variants, memory per cell, the reference kernel).
target_link_libraries(lbib_bench_fluid PRIVATE lbib_core)
# Membrane force per term and the fluid / IBM / membrane split of an RBC suspension (C ABI only).
add_executable(lbib_bench_membrane bench_membrane.cpp)
target_link_libraries(lbib_bench_membrane PRIVATE lbib lbib_warnings lbib_options)
# The dense RBC suspension: fluid / IBM / membrane parts, per-node costs, cost growth, guards (C ABI,
# plus the copy-bandwidth helper of bench_common.hpp, which needs lib/fluid's huge-page advice).
add_executable(lbib_bench_suspension bench_suspension.cpp)
target_link_libraries(lbib_bench_suspension PRIVATE lbib lbib_core lbib_warnings lbib_options)
if(LBIB_OPENMP)
  target_link_libraries(lbib_bench_suspension PRIVATE OpenMP::OpenMP_CXX)
endif()
# Two builds of the library against each other in one process (dlopen; C ABI only).
add_executable(lbib_bench_ab bench_ab.cpp)
target_link_libraries(lbib_bench_ab PRIVATE lbib_warnings lbib_options ${CMAKE_DL_LIBS})
target_include_directories(lbib_bench_ab PRIVATE ${PROJECT_SOURCE_DIR}/include)
# Not timed tests: each benchmark refuses what is not a number it takes (--help
# included) with its usage and status 2, instead of running a default case.
if(LBIB_BUILD_TESTS)
  foreach(bench lbib_bench_fluid lbib_bench_membrane lbib_bench_suspension)
    add_test(NAME ${bench}_usage
             COMMAND sh -c "\"$0\" --help 2>&1 | grep -q usage: && { \"$0\" --help >/dev/null 2>&1; test $? -eq 2; }"
                     $<TARGET_FILE:${bench}>)
    set_tests_properties(${bench}_usage PROPERTIES LABELS unit)
  endforeach()
endif()
