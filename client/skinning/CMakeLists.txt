# posecast_skinning — CPU reference skinning (linear blend and dual quaternion), GLM only.
# posecast_mesh_asset — a rig's skinned mesh from glTF/GLB bytes (through the importer).
add_library(posecast_skinning STATIC skinning.cc skin_mesh.cc)
add_library(posecast::skinning ALIAS posecast_skinning)
posecast_defaults(posecast_skinning)
target_link_libraries(posecast_skinning PUBLIC glm::glm)

add_library(posecast_mesh_asset STATIC mesh_asset.cc)
add_library(posecast::mesh_asset ALIAS posecast_mesh_asset)
posecast_defaults(posecast_mesh_asset)
target_link_libraries(posecast_mesh_asset PUBLIC posecast::skinning posecast::anim_import)
