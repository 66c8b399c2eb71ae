// The navmesh build parameters. Defaults are the challenge's (spec/CHALLENGE.md, "Navmesh"):
// habitat rebuilt its navmeshes for the agent with these Recast settings.
#pragma once

namespace onav::sim {

struct NavMeshParams {
  float cell_size = 0.05f;             // metres, horizontal voxel size
  float cell_height = 0.2f;            // metres, vertical voxel size
  float agent_height = 0.88f;          // metres
  float agent_radius = 0.18f;          // metres
  float agent_max_climb = 0.2f;        // metres
  float agent_max_slope_deg = 45.0f;   // degrees
  float region_min_size = 20;          // cells (squared in Recast's terms)
  float region_merge_size = 20;        // cells
  float edge_max_len = 12.0f;          // metres, as habitat passed it
  float edge_max_error = 1.3f;         // cells
  int verts_per_poly = 6;
  float detail_sample_dist = 6.0f;     // cells
  float detail_sample_max_error = 1.0f;// cells
  // 0: one tile over the whole scene with no border, as habitat built its navmeshes; 16..4096:
  // tiles of that many cells a side, for a scene too large for one tile (Detour holds at most
  // 65,535 vertices a tile)
  int tile_size = 0;
};

}  // namespace onav::sim
