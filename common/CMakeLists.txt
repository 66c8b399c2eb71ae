onav_library(onav_common SOURCES agent.cpp categories.cpp check.cpp file.cpp log.cpp vocabulary.cpp DEPS Threads::Threads)
