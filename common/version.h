/*
 * version.h: the version of pvr, printed by --version of every program
 * and used by the Makefile for the Debian package (its one home).
 */
#ifndef PVR_VERSION_H
#define PVR_VERSION_H

#define PVR_VERSION "0.9.0"

#endif
