# src/ecs: world, entities, components, queries, phases, command buffer, jobs.
mt_sources += files()
