# src/cli: the batch subcommands (info, partition, deform, export, solvers) and the argument helpers they share.
mt_app_sources += files('cli.c', 'cmd_info.c', 'cmd_partition.c', 'cmd_deform.c', 'cmd_export.c', 'cmd_solvers.c')
