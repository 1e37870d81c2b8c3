# src/mesh: mesh data, topology, loaders and savers.
mt_sources += files(
  'mesh.c',
  'normals.c',
  'io.c',
  'io_gltf.c',
  'io_obj.c',
  'io_off.c',
  'io_ply.c',
  'io_stl.c',
  'io_save.c',
  'topology.c',
)
