# End-to-end CLI tests: every tests/cli/test_*.sh is run as
#   bash SCRIPT PAMFINGER_BINARY SOURCE_DIR
# in its own scratch directory, and must exit 0 (77: skipped, e.g. no pseudo-terminal).
file(GLOB PF_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.sh)
foreach(script ${PF_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  string(REPLACE "test_" "cli_" tname ${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/${name}.work)
  file(MAKE_DIRECTORY ${work})
  add_test(NAME ${tname} COMMAND bash ${script} $<TARGET_FILE:pamfinger> ${CMAKE_SOURCE_DIR})
  set_tests_properties(${tname} PROPERTIES WORKING_DIRECTORY ${work} TIMEOUT 600
                       SKIP_RETURN_CODE 77)
endforeach()
# The option helpers of the binary (cli/cli_common.c, private to it) tested directly.
add_executable(test_cli_options test_cli_options.c ${CMAKE_SOURCE_DIR}/cli/cli_common.c)
target_include_directories(test_cli_options PRIVATE ${CMAKE_SOURCE_DIR}/cli ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(test_cli_options PRIVATE pf_model)
add_test(NAME cli_options COMMAND test_cli_options)
