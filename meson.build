# morphtable: animate a 3D mesh with your fingers (C11, ECS, Vulkan).
project('morphtable', 'c', 'cpp',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>= 0.63',
  default_options : [
    'c_std=c11',
    'cpp_std=c++14',
    'warning_level=2',
    'buildtype=debugoptimized',
    'b_ndebug=if-release',
  ])

cc = meson.get_compiler('c')
add_project_arguments(cc.get_supported_arguments([
    '-Wshadow', '-Wmissing-prototypes', '-Wstrict-prototypes', '-Wno-unused-parameter',
    '-Wvla', '-fno-strict-aliasing',
  ]), language : 'c')
# POSIX (threads, clock_gettime, realpath, mkstemp) on top of strict C11.
add_project_arguments('-D_POSIX_C_SOURCE=200809L', '-D_DEFAULT_SOURCE', language : ['c', 'cpp'])

m_dep = cc.find_library('m', required : false)
threads_dep = dependency('threads')
dl_dep = cc.find_library('dl', required : false)
vulkan_dep = dependency('vulkan')
glfw_dep = dependency('glfw3', required : get_option('window'))
stb_dep = dependency('stb')
tinygltf_dep = dependency('tinygltf')
cmocka_dep = dependency('cmocka', required : get_option('tests'))
# CHOLMOD (SuiteSparse): Debian's libsuitesparse-dev ships no pkg-config file, so
# the library and its header folder are named here. Link it against OpenBLAS
# (the libblas.so.3 alternative; DESIGN §10) for fast supernodal factorization.
cholmod_inc = include_directories('/usr/include/suitesparse')
cholmod_lib = cc.find_library('cholmod', has_headers : ['cholmod.h'],
  header_include_directories : cholmod_inc)
cholmod_dep = declare_dependency(dependencies : cholmod_lib, include_directories : cholmod_inc)
glslang = find_program('glslangValidator')

inc = include_directories('src', 'third_party')
glfw_args = glfw_dep.found() ? ['-DMT_HAVE_GLFW=1'] : []

# Each folder appends its sources to one of these lists.
mt_sources = []         # core, ecs, mesh, third_party glue: no Vulkan, no window
mt_render_sources = []  # src/render: the only code that touches Vulkan / GLFW windows
mt_systems_sources = [] # src/systems: the world's systems (their own library: tests/test_systems.c reads its objects)
mt_app_sources = []     # src/app.c + src/app, src/cli, src/bench: the app that runs the world
mt_generated = []       # embedded SPIR-V shaders (render library)
mt_asset_generated = [] # embedded default model (app library)

subdir('scripts')
subdir('src/core')
subdir('src/ecs')
subdir('src/mesh')
subdir('src/solver')
subdir('src/input')
subdir('src/anim')
subdir('src/ui')
subdir('third_party')
subdir('shaders')
subdir('assets')
subdir('src/render')
subdir('src/systems')
subdir('src/app')
mt_app_sources += files('src/app.c')
subdir('src/cli')
subdir('src/bench')

# Solver plugins: installed into mt_solver_dir, where the registry looks for them
# (src/solver/registry.h); the ABI header and its pkg-config file let a plugin be
# built out of the tree (docs/solver-mods.md).
mt_solver_dir = get_option('libdir') / 'morphtable' / 'solvers'
mt_solver_args = ['-DMT_SOLVER_SYSTEM_DIR="' + (get_option('prefix') / mt_solver_dir) + '"']
install_headers('src/solver/solver_abi.h', subdir : 'morphtable')
pkg = import('pkgconfig')
pkg.generate(
  name : 'morphtable-solver',
  description : 'The morphtable solver plugin ABI (solver_abi.h): build deformation solver mods',
  subdirs : 'morphtable',
  variables : ['solverdir=${libdir}/morphtable/solvers'])

mt_lib = static_library('mt', mt_sources,
  include_directories : inc,
  c_args : mt_solver_args,
  dependencies : [m_dep, threads_dep, dl_dep, tinygltf_dep, stb_dep, cholmod_dep])
mt_dep = declare_dependency(link_with : mt_lib, include_directories : inc,
  dependencies : [m_dep, threads_dep, dl_dep, cholmod_dep])
# The example solver plugin: solver_abi.h and libc only (nothing of mt_lib).
subdir('src/solver/plugin')

mt_render_lib = static_library('mt_render', mt_render_sources, mt_generated,
  include_directories : inc,
  c_args : glfw_args,
  dependencies : [mt_dep, vulkan_dep, glfw_dep, stb_dep])
mt_render_dep = declare_dependency(link_with : mt_render_lib, include_directories : inc,
  compile_args : glfw_args,
  dependencies : [mt_dep, vulkan_dep, glfw_dep])

mt_systems_lib = static_library('mt_systems', mt_systems_sources,
  include_directories : inc,
  dependencies : [mt_render_dep])
mt_systems_dep = declare_dependency(link_with : mt_systems_lib, include_directories : inc,
  dependencies : [mt_render_dep])

mt_app_lib = static_library('mt_app', mt_app_sources, mt_asset_generated,
  include_directories : inc,
  c_args : glfw_args,
  dependencies : [mt_systems_dep, mt_libinput_dep])
mt_app_dep = declare_dependency(link_with : mt_app_lib, include_directories : inc,
  dependencies : [mt_systems_dep, mt_libinput_dep])

morphtable = executable('morphtable', 'src/main.c',
  include_directories : inc,
  c_args : ['-DMT_VERSION="' + meson.project_version() + '"'] + glfw_args,
  dependencies : [mt_app_dep],
  install : true)

if get_option('tests').allowed() and cmocka_dep.found()
  subdir('tests')
endif
subdir('tests/fuzz')
subdir('tools')
