# tests/design/: the experiment design (identify/design.c). Reads the shipped reference
# inputs from the source tree.
if(TARGET pf_identify)
  add_executable(test_design test_design.c)
  target_link_libraries(test_design PRIVATE pf_identify m)
  target_include_directories(test_design PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(test_design PRIVATE PF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME test_design COMMAND test_design)
  set_tests_properties(test_design PROPERTIES TIMEOUT 300)
endif()
if(TARGET pf_identify)
  add_executable(test_design_goal test_design_goal.c)
  target_link_libraries(test_design_goal PRIVATE pf_identify m)
  target_include_directories(test_design_goal PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  add_test(NAME test_design_goal COMMAND test_design_goal)
  # since its design runs 200 evaluations (not the default 800; see the test's comment) it
  # needs 16-18 s of CPU in Release and 82 s under ASan+UBSan. A timeout is a hang
  # detector, not a speed test (bench/ measures speed): 300 s is 16x the Release CPU time
  # (room for a load of 9-12 on the shared 2-core machine), 600 s under the sanitizers (7x)
  if(PF_SANITIZE)
    set_tests_properties(test_design_goal PROPERTIES TIMEOUT 600)
  else()
    set_tests_properties(test_design_goal PROPERTIES TIMEOUT 300)
  endif()
endif()
