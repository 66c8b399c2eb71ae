onav_test(baselines_test SOURCE baselines_test.cpp DEPS onav_baselines onav_client)
