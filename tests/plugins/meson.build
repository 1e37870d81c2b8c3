# Test-only solver plugins: each breaks one rule of the ABI (tests/test_registry.c and
# tests/test_solver_mods.c load them).
# name : [source, c_args]
test_plugin_defs = {
  'bad_abi' : ['bad_abi.c', []],
  'no_entry' : ['no_entry.c', []],
  'null_vtable' : ['variant.c', ['-DVARIANT_NULL']],
  'no_solve' : ['variant.c', ['-DVARIANT_NO_SOLVE']],
  'builtin_name' : ['variant.c', ['-DVARIANT_BUILTIN_NAME']],
  'good' : ['variant.c', ['-DVARIANT_GOOD']],
  'good_twin' : ['variant.c', ['-DVARIANT_GOOD_TWIN']],
  'bind_error' : ['variant.c', ['-DVARIANT_BIND_ERROR']],
  'solve_error' : ['variant.c', ['-DVARIANT_SOLVE_ERROR']],
  'solve_nan' : ['variant.c', ['-DVARIANT_SOLVE_NAN']],
  'solve_short' : ['variant.c', ['-DVARIANT_SOLVE_SHORT']],
  'solve_long' : ['variant.c', ['-DVARIANT_SOLVE_LONG']],
  'crash_on_load' : ['variant.c', ['-DVARIANT_CRASH_ON_LOAD']],
}
test_plugins = []
foreach name, def : test_plugin_defs
  p = shared_module('test-plugin-' + name, def[0],
    name_prefix : '',
    c_args : def[1],
    include_directories : inc,
    dependencies : [m_dep],
    gnu_symbol_visibility : 'hidden',
    build_by_default : true)
  test_plugins += p
  test_env.set('MORPHTABLE_TEST_PLUGIN_' + name.to_upper(), p.full_path())
endforeach
