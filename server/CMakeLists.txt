add_subdirectory(sim)
add_subdirectory(task)
add_subdirectory(service)
add_subdirectory(main)
