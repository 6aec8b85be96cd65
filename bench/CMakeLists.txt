# bench/: benchmarks (not tests: timing lives here). `bench/run` builds and runs them.
# Every bench/bench_*.c is one executable linking the front-end libraries.
file(GLOB PF_BENCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.c)
foreach(src ${PF_BENCH_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pf_model)
  foreach(lib pf_optimize pf_sensitivity pf_identify)
    if(TARGET ${lib})
      target_link_libraries(${name} PRIVATE ${lib})
    endif()
  endforeach()
endforeach()

# bench_identify reads datasets/synthetic/steps_noisy.csv from the source tree by default.
if(TARGET bench_identify)
  target_compile_definitions(bench_identify PRIVATE PF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(bench_identify PRIVATE PkgConfig::GSL)
endif()

# coverage_identify: the identification's stress harness (docs/identify.md, stress study);
# it shares the rig-like recording generator of the identify tests. Not a CTest test.
if(TARGET pf_identify)
  add_executable(coverage_identify coverage_identify.c)
  target_link_libraries(coverage_identify PRIVATE pf_identify pf_model PkgConfig::GSL m)
endif()

# sweep_accuracy: the wide accuracy sweep of docs/model.md section 13 (minutes; not a test).
add_executable(sweep_accuracy ${CMAKE_CURRENT_SOURCE_DIR}/sweep_accuracy.c)
target_link_libraries(sweep_accuracy PRIVATE pf_model)
