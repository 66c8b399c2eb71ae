onav_library(onav_common SOURCES check.cpp file.cpp log.cpp DEPS Threads::Threads)
