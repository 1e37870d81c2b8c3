# libFuzzer harnesses, one per loader or parser (fuzz_<name>.c). Built with -Dfuzz=true and CC=clang;
# scripts/test.sh also instruments the whole library (-fsanitize=fuzzer-no-link + ASan/UBSan).
fuzz_targets = [
  'obj',
  'off',
  'ply',
  'stl',
  'gltf',
  'glb',
  'replay',
  'config',
  'recording',
]
if get_option('fuzz')
  foreach name : fuzz_targets
    executable('fuzz_' + name, 'fuzz_' + name + '.c',
      include_directories : inc,
      c_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'],
      dependencies : name == 'config' ? [mt_app_dep] : [mt_dep])
  endforeach
endif
