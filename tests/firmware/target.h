/* What the firmware tests' start-up gives a program: printing and exiting through semihosting. */
#ifndef GYROCAL_TEST_TARGET_H
#define GYROCAL_TEST_TARGET_H
void target_print(const char* text);
void target_exit(int status);
#endif
