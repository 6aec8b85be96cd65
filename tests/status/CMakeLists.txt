# tests/status/: the common module's pieces. test_random: the one RNG and Latin hypercube
# (status/pf_random.h); test_lhs_users: the three users of a Latin hypercube (identify's
# multi-start, the design's robust points, sensitivity's pf_lhs) draw from that one sampler.
add_executable(test_random test_random.c)
target_link_libraries(test_random PRIVATE pf_status m)
add_test(NAME status_random COMMAND test_random)

if(TARGET pf_identify)
  add_executable(test_lhs_users test_lhs_users.c)
  target_link_libraries(test_lhs_users PRIVATE pf_identify pf_sensitivity m)
  target_compile_definitions(test_lhs_users PRIVATE PF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME status_lhs_users COMMAND test_lhs_users)
  set_tests_properties(status_lhs_users PROPERTIES TIMEOUT 120)
endif()

# test_outset: one output name in several spellings (status/file.c's output transaction).
add_executable(test_outset test_outset.c)
target_include_directories(test_outset PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(test_outset PRIVATE pf_status m)
add_test(NAME status_outset COMMAND test_outset)
