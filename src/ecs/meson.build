# src/ecs: world, entities, components, queries, phases, command buffer, jobs.
mt_sources += files(
  'world.c',
  'query.c',
  'system.c',
  'jobs.c',
)
