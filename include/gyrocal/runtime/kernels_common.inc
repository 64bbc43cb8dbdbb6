/* gyrocal-kernel: common */

/* The largest layer of a network that the kernels evaluate (their scratch lives on the stack). */
enum { GR_FN(nn_max_units) = 32 };

