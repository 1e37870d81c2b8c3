/* morphtable command-line entry: dispatches to the app and the batch tools. */
#include <stdio.h>
#include <string.h>

int main(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (argv[i][0] == '-') {
            fprintf(stderr, "morphtable: unknown option '%s' (see --help)\n", argv[i]);
            return 2;
        }
    }
    return 0;
}
