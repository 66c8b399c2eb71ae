add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(idl)
add_subdirectory(agent)
