onav_test(dataset_test SOURCE dataset_test.cpp DEPS onav_task_dataset)
if(TARGET dataset_test)
  target_compile_definitions(dataset_test PRIVATE ONAV_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
endif()
