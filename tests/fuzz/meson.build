# libFuzzer harnesses, one per loader or parser: fuzz_<name>, from fuzz_mesh.c for the mesh readers
# (the format set per target) and fuzz_<name>.c for the rest. Built with -Dfuzz=true and CC=clang;
# scripts/test.sh also instruments the whole library (-fsanitize=fuzzer-no-link + ASan/UBSan).
fuzz_mesh_formats = ['obj', 'off', 'ply', 'stl', 'gltf', 'glb']
fuzz_targets = [
  'image',
  'mtl',
  'replay',
  'config',
  'recording',
]
if get_option('fuzz')
  foreach name : fuzz_mesh_formats
    executable('fuzz_' + name, 'fuzz_mesh.c',
      include_directories : inc,
      c_args : ['-fsanitize=fuzzer,address,undefined',
                '-DFUZZ_FORMAT=MESH_FORMAT_' + name.to_upper(),
                '-DFUZZ_PATH="fuzz.' + name + '"'],
      link_args : ['-fsanitize=fuzzer,address,undefined'],
      dependencies : [mt_dep])
  endforeach
  foreach name : fuzz_targets
    executable('fuzz_' + name, 'fuzz_' + name + '.c',
      include_directories : inc,
      c_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'],
      dependencies : name == 'config' ? [mt_app_dep] : [mt_dep])
  endforeach
endif
