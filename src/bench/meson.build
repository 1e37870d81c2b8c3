# src/bench: `morphtable bench ...`, one file per benchmark and the dispatcher.
mt_app_sources += files('bench.c', 'bench_partition.c', 'bench_deform.c', 'bench_volume.c', 'bench_frame.c',
  'bench_export.c')
