onav_test(categories_test SOURCE categories_test.cpp DEPS onav_common)
onav_test(hash_test SOURCE hash_test.cpp DEPS onav_common)
onav_test(random_test SOURCE random_test.cpp DEPS onav_common)
onav_test(duration_test SOURCE duration_test.cpp DEPS onav_common)
