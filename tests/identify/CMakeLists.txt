# tests/identify/: unit tests of the identify module.
# test_lsq: the Ceres shim pf_lsq (identify/pf_lsq.h).
add_executable(test_lsq test_lsq.c)
target_link_libraries(test_lsq PRIVATE pf_lsq pf_model m)
add_test(NAME lsq COMMAND test_lsq)
set_tests_properties(lsq PROPERTIES TIMEOUT 60)

# --- tests of pf_identify (identify/*.c) go below, once that library exists ----------
if(TARGET pf_identify)
  file(GLOB PF_TEST_IDENTIFY_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_identify*.c)
  foreach(src ${PF_TEST_IDENTIFY_SRC})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE pf_identify m)
    # the synthetic runs are read from the source tree
    target_compile_definitions(${name} PRIVATE PF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    add_test(NAME ${name} COMMAND ${name})
  endforeach()
endif()

# test_identify (identify/pf_identify.h): built by the glob above.
if(TARGET test_identify)
  target_link_libraries(test_identify PRIVATE PkgConfig::GSL)
  set_tests_properties(test_identify PROPERTIES TIMEOUT 300)
endif()

# test_identify_coverage: 24 rig-like recordings (fewer under the sanitizers, where the
# coverage criterion is not asserted, only that the fits run and stay sane).
if(TARGET test_identify_coverage)
  target_link_libraries(test_identify_coverage PRIVATE PkgConfig::GSL)
  if(PF_SANITIZE)
    target_compile_definitions(test_identify_coverage PRIVATE PF_COVERAGE_REPLICATES=4)
  endif()
  set_tests_properties(test_identify_coverage PROPERTIES TIMEOUT 300)
endif()

# The accuracy guard's tests (datasets/synthetic/steps_noisy.csv or steps_clean.csv):
# test_identify_fdguard, central differences across the guard's refine decision;
# test_identify_guardwarn, identify names the guard's warnings on its simulations at the
# estimate; test_identify_drawguard, the covariance's angle-error draws across that decision.
foreach(name test_identify_fdguard test_identify_guardwarn test_identify_drawguard)
  if(TARGET ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 120)
  endif()
endforeach()
