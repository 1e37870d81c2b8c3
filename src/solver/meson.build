# src/solver: the swappable deformation solvers, their registry and the CHOLMOD wrapper.
# sparse.c is the only file that includes cholmod.h (STYLE: boundaries).
mt_sources += files(
  'sparse.c',
  'laplacian.c',
  'laplacian_assemble.c',
  'registry.c',
  'plugins.c',
  'solver_common.c',
  'roi.c',
  'roi_ball.c',
  'polar.c',
  'cotan.c',
  'arap.c',
  'laplacian_rot.c',
  'volume.c',
  'volume_bind.c',
  'volume_kernels.c',
  'volume_mesh.c',
  'volume_set.c',
  'volume_cubic.c',
)
