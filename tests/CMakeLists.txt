find_package(doctest REQUIRED)
# One executable per tests/test_*.cpp; each process gets its own PoCL kernel cache
# (several processes sharing one cache can crash PoCL).
file(GLOB SEMM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(REMOVE_ITEM SEMM_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_util.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/test_main.cpp)  # support code (doctest main, helpers), not tests
add_library(semm_test_main STATIC test_main.cpp test_util.cpp op_check.cpp)
target_link_libraries(semm_test_main PUBLIC semm doctest::doctest)
target_compile_definitions(semm_test_main PUBLIC SEMM_SHARED_DIR="${SEMM_SHARED_DIR}"
  SEMM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEMM_BINARY_DIR="${PROJECT_BINARY_DIR}")
foreach(src ${SEMM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE semm_test_main)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl_cache/${name};SEMM_SHARED=${SEMM_SHARED_DIR}"
    TIMEOUT 1500)
endforeach()
# The parity tests (units, one training step with lazy R1) once more with every even-sized
# stride-1 3x3 convolution on the Winograd F(2x2) kernels, not only the large ones, and once with
# every one whose sizes are multiples of 4 on F(4x4).
foreach(name test_golden_units test_train_step)
  foreach(mode all all4)
    set(run ${name}_winograd)
    if(mode STREQUAL "all4")
      set(run ${name}_winograd4)
    endif()
    add_test(NAME ${run} COMMAND ${name})
    set_tests_properties(${run} PROPERTIES
      ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl_cache/${run};SEMM_SHARED=${SEMM_SHARED_DIR};SEMM_WINOGRAD=${mode}"
      TIMEOUT 1500)
  endforeach()
endforeach()

# The installed package works for a program outside the tree.
add_test(NAME consumer_package COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
set_tests_properties(consumer_package PROPERTIES
  ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl_cache/consumer_package" TIMEOUT 900)
include(${CMAKE_CURRENT_SOURCE_DIR}/editor.cmake)

# semm train and the PyTorch twin agree on the first G step on real data (skips without ../shared or torch).
if(TARGET twin_batches AND TARGET semm_cli)
  add_test(NAME twin_training COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/twin_training_test.sh ${PROJECT_BINARY_DIR}
           ${SEMM_SHARED_DIR} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/twin_training)
  set_tests_properties(twin_training PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
    ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl_cache/twin_training")
endif()
