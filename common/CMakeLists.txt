onav_library(onav_common SOURCES check.cpp log.cpp DEPS Threads::Threads)
