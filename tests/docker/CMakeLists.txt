# The Docker images and compose.yaml, for real (docker/README.md): a private engine started for
# the run (docker/engine: its own socket and data root under this build folder, a debootstrapped
# base image), the images built from this build tree, then compose runs, cuts and kills, checked
# by their run directories. Needs root and scripts/setup's docker.io, debootstrap and
# docker-compose; CI has them. Fixtures order it: engine -> images -> the tests -> engine stop.
set(_docker_dir ${CMAKE_CURRENT_SOURCE_DIR})
function(onav_docker_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "FIXTURES_SETUP;FIXTURES_REQUIRED;FIXTURES_CLEANUP" ${ARGN})
  add_test(NAME docker.${name} COMMAND ${_docker_dir}/${name}.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(docker.${name} PROPERTIES LABELS docker TIMEOUT ${ARG_TIMEOUT})
  foreach(_kind SETUP REQUIRED CLEANUP)
    if(ARG_FIXTURES_${_kind})
      set_property(TEST docker.${name} PROPERTY FIXTURES_${_kind} ${ARG_FIXTURES_${_kind}})
    endif()
  endforeach()
endfunction()

onav_docker_test(engine_start TIMEOUT 600 FIXTURES_SETUP docker_engine)
onav_docker_test(engine_stop TIMEOUT 120 FIXTURES_CLEANUP docker_engine)
onav_docker_test(images TIMEOUT 900 FIXTURES_SETUP docker_images FIXTURES_REQUIRED docker_engine)
foreach(_t compose_run link_cut agent_killed agent_isolation secure_run habitat_run)
  onav_docker_test(${_t} TIMEOUT 600 FIXTURES_REQUIRED "docker_engine;docker_images")
endforeach()
# docker/README.md's commands as written (a split, two evaluations, the leaderboard, the CI on the
# starter's 200 episodes), then the random baseline's CI run and a refused mode: about 10
# minutes on 2 cores alone
onav_docker_test(walkthrough TIMEOUT 1800 FIXTURES_REQUIRED "docker_engine;docker_images")
