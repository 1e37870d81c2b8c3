# shaders: GLSL compiled to SPIR-V at build time; a shader error fails the build.
# Each stage becomes <name>.spv (glslangValidator exits non-zero on any GLSL
# error, which fails the custom_target) and is then embedded as the C array
# mt_shader_<name> (e.g. mt_shader_mesh_vert), 16-byte aligned by embed.
shader_sources = [
  'mesh.vert',
  'mesh.frag',
  'overlay.vert',
  'overlay.frag',
  'overlay_layer.vert',
  'overlay_layer.frag',
]

foreach src : shader_sources
  sym = 'mt_shader_' + src.underscorify()
  spv = custom_target(src.underscorify() + '_spv',
    input : src,
    output : src + '.spv',
    command : [glslang, '-V', '--target-env', 'vulkan1.1', '-o', '@OUTPUT@', '@INPUT@'])
  mt_generated += custom_target(src.underscorify() + '_spv_c',
    input : spv,
    output : src.underscorify() + '_spv.c',
    command : [embed_exe, '@INPUT@', '@OUTPUT@', sym])
endforeach
