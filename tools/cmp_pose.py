#!/usr/bin/env python3
"""cmp_pose.py A B [DIAG]: the largest difference of two reach_frames poses (raw doubles), and over DIAG."""
import struct, sys
a = open(sys.argv[1], 'rb').read(); b = open(sys.argv[2], 'rb').read()
if len(a) != len(b):
    sys.exit('sizes differ')
n = len(a) // 8
x = struct.unpack('%dd' % n, a); y = struct.unpack('%dd' % n, b)
m = max(abs(p - q) for p, q in zip(x, y))
print('identical' if a == b else 'max |diff| %.3e' % m + (' = %.3e of the diagonal' % (m / float(sys.argv[3])) if len(sys.argv) > 3 else ''))
