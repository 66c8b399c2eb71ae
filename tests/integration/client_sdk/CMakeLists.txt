# A team's own C++ agent built against the installed client library (cmake --install
# --component agent, as in the agent image): find_package(onav-client) -> onav::client.
cmake_minimum_required(VERSION 3.25)
project(team_agent LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(onav-client REQUIRED)
add_executable(team-agent team_agent.cpp)
target_link_libraries(team-agent PRIVATE onav::client)
