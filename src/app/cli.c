#include "app/cli.h"

#include <stdio.h>
#include <string.h>

int cli_main(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        printf("usage: bounce CMD [options]\n");
        return argc < 2 ? 2 : 0;
    }
    fprintf(stderr, "bounce: error: unknown command '%s' (see bounce --help)\n", argv[1]);
    return 2;
}
