onav_test(categories_test SOURCE categories_test.cpp DEPS onav_common)
