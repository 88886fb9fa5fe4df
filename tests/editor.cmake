# The interactive editor under Xvfb (tests/editor_xvfb_test.sh); the script skips with a message
# and exits 0 when xvfb-run / Xvfb or xdotool are missing. Included from tests/CMakeLists.txt.
if(TARGET semm-editor)
  add_test(NAME editor_xvfb
           COMMAND ${CMAKE_CURRENT_LIST_DIR}/editor_xvfb_test.sh $<TARGET_FILE:semm-editor>
                   ${PROJECT_BINARY_DIR}/test_tmp/editor_xvfb)
  set_tests_properties(editor_xvfb PROPERTIES
    ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl_cache/editor_xvfb;SEMM_QUIET=1"
    TIMEOUT 300)
endif()
