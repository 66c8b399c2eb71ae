# The simulator, one library per component so that each names exactly what it links.
# onav_sim (an interface target) is all of them.

find_path(RECAST_INCLUDE_DIR Recast.h PATH_SUFFIXES recastnavigation REQUIRED)
find_library(RECAST_LIBRARY Recast REQUIRED)
find_library(DETOUR_LIBRARY Detour REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
find_package(assimp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_library(EGL_LIBRARY EGL REQUIRED)
find_library(GLES_LIBRARY GLESv2 REQUIRED)

# scene model, poses and the navmesh (a Scene owns its navmesh)
onav_library(onav_sim_core
  SOURCES pose.cpp scene.cpp shapes.cpp shading.cpp navmesh.cpp
  DEPS onav_common Eigen3::Eigen
  PRIVATE_DEPS ${DETOUR_LIBRARY} ${RECAST_LIBRARY})
target_include_directories(onav_sim_core PRIVATE ${RECAST_INCLUDE_DIR})

# the agent's body against the static trimesh
onav_library(onav_sim_body SOURCES body.cpp DEPS onav_sim_core PRIVATE_DEPS PkgConfig::ODE)

# the headless EGL renderer
onav_library(onav_sim_render SOURCES renderer.cpp egl_context.cpp gl_program.cpp
  DEPS onav_sim_core PRIVATE_DEPS ${EGL_LIBRARY} ${GLES_LIBRARY})

# procedural houses
onav_library(onav_sim_procgen SOURCES house_generator.cpp house_shapes.cpp DEPS onav_sim_core)

# scene files: onav's own glb + sidecar, MP3D, HM3D (render meshes' textures decoded by OpenCV); the scene cache
onav_library(onav_sim_io SOURCES scene_io.cpp mp3d.cpp hm3d.cpp scene_loader.cpp ply.cpp render_mesh.cpp
  DEPS onav_sim_core PRIVATE_DEPS assimp::assimp nlohmann_json::nlohmann_json ${OpenCV_LIBS})
if(TARGET onav_sim_io)
  target_include_directories(onav_sim_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

# top-down maps and previews (OpenCV)
onav_library(onav_sim_viz SOURCES topdown.cpp DEPS onav_sim_core onav_sim_render
  PRIVATE_DEPS ${OpenCV_LIBS})
if(TARGET onav_sim_viz)
  target_include_directories(onav_sim_viz SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

add_library(onav_sim INTERFACE)
target_link_libraries(onav_sim INTERFACE onav_sim_core onav_sim_body onav_sim_render
  onav_sim_procgen onav_sim_io onav_sim_viz)
