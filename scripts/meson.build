# Build-time helpers.
embed_exe = executable('embed', 'embed.c', native : true)
