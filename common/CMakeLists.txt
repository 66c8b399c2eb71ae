onav_library(onav_common SOURCES categories.cpp check.cpp file.cpp log.cpp DEPS Threads::Threads)
