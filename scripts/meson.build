# Build-time helpers.
embed_exe = executable('embed', 'embed.c', native : true)
# The UI font atlas (src/ui/meson.build); stb_truetype is header-only.
bake_font_exe = executable('bake_font', 'bake_font.c', native : true,
  dependencies : meson.get_compiler('c', native : true).find_library('m', required : false))
