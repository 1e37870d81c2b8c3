# Developer tools (not installed): tools/reach_frames.c, bench deform's arap-reach case for callgrind.
reach_frames = executable('reach_frames', 'reach_frames.c', include_directories : inc,
  dependencies : [mt_app_dep], install : false)
