# src/mesh: mesh data, topology, loaders and savers.
mt_sources += files(
  'mesh.c',
)
