/* Test plugin that is a valid shared object but exports no solver entry point. */
#include <stdint.h>

/* A near miss of MT_SOLVER_ENTRY_SYMBOL, so the test also shows that the
 * lookup is exact. */
__attribute__((visibility("default"))) int morphtable_solver_entry_v0(uint32_t host_abi_version);

__attribute__((visibility("default"))) int morphtable_solver_entry_v0(uint32_t host_abi_version)
{
    return (int)host_abi_version;
}
