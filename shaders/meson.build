# shaders: GLSL compiled to SPIR-V at build time; a shader error fails the build.
