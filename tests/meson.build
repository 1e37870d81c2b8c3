# Tests: cmocka executables registered in a loop, by suite. They run from the
# project root so that ../shared/assets/... resolves.
test_helpers = static_library('mt_test_helpers', 'helpers.c', 'shapes.c',
  include_directories : inc, dependencies : [cmocka_dep])
test_helpers_dep = declare_dependency(link_with : test_helpers,
  include_directories : include_directories('.'), dependencies : [cmocka_dep])

test_env = environment()
test_env.set('MORPHTABLE_SOURCE_ROOT', meson.project_source_root())
test_env.set('MORPHTABLE_BUILD_ROOT', meson.project_build_root())
# Sanitizer builds: leaks inside the Vulkan validation layer are not ours (see the file).
test_env.set('LSAN_OPTIONS', 'suppressions=' + meson.project_source_root() / 'tests' / 'lsan.supp')
test_env.set('MORPHTABLE_BIN', morphtable.full_path())
# tests/test_systems.c reads the systems' objects (nm) to check that no system calls another.
test_env.set('MORPHTABLE_SYSTEMS_LIB', mt_systems_lib.full_path())
# Solver plugins (tests/test_registry.c, tests/test_solver_mods.c): the example mod and the broken test ones.
test_env.set('MORPHTABLE_SOLVER_PLUGIN_BIHARMONIC', solver_plugin_biharmonic.full_path())
test_env.set('MORPHTABLE_SOLVER_SYSTEM_DIR', get_option('prefix') / mt_solver_dir)
# tests/test_solver_mods.c installs the ABI header with meson and finds it with pkg-config.
test_env.set('MORPHTABLE_MESON', find_program('meson').full_path())
test_env.set('MORPHTABLE_PKGCONFIG_DIR', get_option('prefix') / get_option('libdir') / 'pkgconfig')
subdir('plugins')
# Extra targets a test needs built before it runs (name : targets).
unit_test_depends = {
  'registry' : test_plugins + [solver_plugin_biharmonic],
  'config' : [morphtable] + test_plugins, # --kiosk/--config through the binary, solver_plugin
  'systems' : [mt_systems_lib], # its objects, read with nm
}

# name : dependencies (each test is tests/test_<name>.c). One line per test.
# test_volume's meshes, ROIs and checks, in a file of their own.
volume_fixtures_dep = declare_dependency(sources : files('volume_fixtures.c'))
roi_fixtures_dep = declare_dependency(sources : files('roi_fixtures.c'))

unit_tests = {
  'bvh' : [],
  'pick' : [],
  'mesh' : [],
  'vcache' : [],
  'ecs' : [],
  'jobs' : [],
  'io' : [],
  'malformed' : [],
  'gltf' : [],
  'gltf_malformed' : [],
  'normals' : [],
  'materials' : [stb_dep],
  'partition' : [],
  'segment' : [],
  'maxflow' : [],
  'partition_salient' : [],
  'partition_edit' : [],
  'curvature' : [],
  'geodesic' : [],
  'dijkstra' : [],
  'registry' : [],
  'roi' : [roi_fixtures_dep],
  'roi_ball' : [roi_fixtures_dep],
  'solver_common' : [],
  'sparse' : [],
  'laplacian' : [],
  'arap' : [],
  'arap_reach' : [],
  'posing' : [],
  'polar' : [],
  'volume' : [volume_fixtures_dep],
  'replay' : [],
  'gesture' : [],
  'arcball' : [],
  'config' : [mt_app_dep],
  'log' : [],
  'ui' : [],
  'recording' : [],
  'systems' : [],
  'error' : [],
  'atomic_file' : [],
  'input_file' : [],
  'event_queue' : [],
}
render_tests = {
  'render' : [stb_dep],
  'render_update' : [],
}

foreach name, deps : unit_tests
  t = executable('test_' + name, 'test_' + name + '.c',
    include_directories : inc, dependencies : [mt_dep, test_helpers_dep] + deps)
  test(name, t, suite : 'unit', workdir : meson.project_source_root(), env : test_env,
    depends : unit_test_depends.get(name, []), timeout : 300)
endforeach

# The default solver over every closed organic mesh with more drags (tests/test_posing.c --all): the
# `slow` suite, left out of a plain `meson test` (and so of scripts/test.sh) by the default test setup;
# `meson test -C build --setup full --suite slow` runs it.
test_posing_all = executable('test_posing_all', 'test_posing.c', include_directories : inc,
  dependencies : [mt_dep, test_helpers_dep])
test('posing_all', test_posing_all, args : ['--all'], suite : 'slow', workdir : meson.project_source_root(),
  env : test_env, timeout : 3600)
add_test_setup('quick', exclude_suites : ['slow'], is_default : true)
add_test_setup('full')

foreach name, deps : render_tests
  t = executable('test_' + name, 'test_' + name + '.c',
    include_directories : inc, dependencies : [mt_render_dep, test_helpers_dep] + deps)
  test(name, t, suite : 'render', workdir : meson.project_source_root(), env : test_env,
    timeout : 600, is_parallel : false)
endforeach

# The libinput backend against a scripted fake libinput: every call it makes is
# replaced at link time (src/input/meson.build lists them).
if mt_have_libinput
  t = executable('test_libinput', 'test_libinput.c', include_directories : inc,
    link_args : '-Wl,--wrap=' + ',--wrap='.join(mt_libinput_wraps),
    dependencies : [mt_libinput_test_dep, mt_dep, test_helpers_dep])
  test('libinput', t, suite : 'unit', workdir : meson.project_source_root(), env : test_env, timeout : 300)
endif

# The systems in a world of their own (no renderer): each registers only what it needs.
system_tests = {
  'deform_system' : [],
  'controls' : [],
}
foreach name, deps : system_tests
  t = executable('test_' + name, 'test_' + name + '.c',
    include_directories : inc, dependencies : [mt_app_dep, test_helpers_dep] + deps)
  test(name, t, suite : 'unit', workdir : meson.project_source_root(), env : test_env,
    timeout : 300)
endforeach

# The whole app in-process on lavapipe (replays, captures): the render suite.
app_tests = {
  'interaction' : [stb_dep],
  'parts' : [], # part edits by touch (issue 14)
  'app' : [], # systems left out (the recorder)
  'appearance' : [stb_dep],
  'soak' : [],
  'record' : [stb_dep],
}
foreach name, deps : app_tests
  t = executable('test_' + name, 'test_' + name + '.c',
    include_directories : inc, dependencies : [mt_app_dep, test_helpers_dep] + deps)
  test(name, t, suite : 'render', workdir : meson.project_source_root(), env : test_env,
    timeout : 600, is_parallel : false)
endforeach

# Animation export (src/anim, src/cli/cmd_export.c): the store, the reduction and the .glb in-process, read back
# with tinygltf (export_gltf_reader.cc) and the Khronos validator when installed (scripts/install-test-tools.sh);
# `--cli`: `morphtable export` through the binary, which replays through the renderer (render suite).
test_export = executable('test_export', 'test_export.c', 'export_gltf_reader.cc',
  include_directories : inc, dependencies : [mt_dep, test_helpers_dep, tinygltf_dep])
test('export', test_export, suite : 'unit', workdir : meson.project_source_root(), env : test_env,
  timeout : 300)
test('export_cli', test_export, args : ['--cli'], suite : 'render', workdir : meson.project_source_root(),
  env : test_env, depends : morphtable, timeout : 600, is_parallel : false)
# The .glb's appearance (texture coordinates across seams, colours, materials, images): tinygltf, the
# validator and Blender when installed.
test_glb = executable('test_glb', 'test_glb.c', 'export_gltf_reader.cc',
  include_directories : inc, dependencies : [mt_dep, test_helpers_dep, tinygltf_dep, stb_dep])
test('glb', test_glb, suite : 'unit', workdir : meson.project_source_root(), env : test_env, timeout : 300)

# Solver mods end to end: the example built out of the tree from an installed header
# (meson install --destdir), installed plugins, the fallback, the command-line errors.
test_solver_mods = executable('test_solver_mods', 'test_solver_mods.c', dependencies : [test_helpers_dep, m_dep])
test('solver_mods', test_solver_mods, suite : 'render', workdir : meson.project_source_root(),
  env : test_env, depends : [morphtable, solver_plugin_biharmonic] + test_plugins, timeout : 600,
  is_parallel : false)

# The command-line contract, end to end through the built binary.
test_cli = executable('test_cli', 'test_cli.c', dependencies : [test_helpers_dep])
test('cli', test_cli, suite : 'render', workdir : meson.project_source_root(), env : test_env,
  depends : morphtable, timeout : 600, is_parallel : false)
# Hostile input through the binary (issue 16): special files as outputs and inputs, control bytes, captures.
test_cli_safety = executable('test_cli_safety', 'test_cli_safety.c', dependencies : [test_helpers_dep])
test('cli_safety', test_cli_safety, suite : 'render', workdir : meson.project_source_root(), env : test_env,
  depends : morphtable, timeout : 600, is_parallel : false)

