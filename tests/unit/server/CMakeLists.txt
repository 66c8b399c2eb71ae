add_subdirectory(sim)
add_subdirectory(task)
add_subdirectory(service)
