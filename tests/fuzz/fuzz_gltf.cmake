# glTF importer fuzz target: bytes as .gltf/.glb (by content) and wrapped as a GLB JSON chunk.
posecast_add_fuzzer(fuzz_gltf LIBS posecast::anim_import posecast::anim posecast::mesh_asset)
