# libFuzzer harnesses, one per loader (fuzz_<name>.c). Built with -Dfuzz=true and CC=clang.
fuzz_targets = [
]
if get_option('fuzz')
  foreach name : fuzz_targets
    executable('fuzz_' + name, 'fuzz_' + name + '.c',
      include_directories : inc,
      c_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'],
      dependencies : [mt_dep])
  endforeach
endif
