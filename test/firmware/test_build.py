"""
Build both ARM images from scratch and check their flags, layout and size.

The images are built in a temporary directory with the firmware's Makefile (arm-none-eabi-gcc,
-Wall -Wextra -Werror); flash and RAM use, as arm-none-eabi-size reports them, must stay under
the limits below, far inside the STM32F411's 512 KB and 128 KB.
"""

import os
import re
import struct
import subprocess
import sys

import firmware_harness as h
import pytest

# Limits this firmware keeps to: an eighth of the flash; a quarter of the RAM for .data and
# .bss, leaving at least 96 KB for the stack (the linker also checks a 4 KB minimum).
FLASH_LIMIT = 64 * 1024
RAM_LIMIT = 32 * 1024
FLASH_ORIGIN = 0x08000000
RAM_END = 0x20000000 + 128 * 1024
_REPORT = re.compile(r'firmware (\w+): flash (\d+) of (\d+) bytes .*?RAM (\d+) of (\d+) bytes')
_COMPILE = re.compile(r'^arm-none-eabi-gcc .* -c (\S+\.c) ', re.MULTILINE)
REQUIRED_FLAGS = ('-mcpu=cortex-m4', '-mthumb', '-mfloat-abi=hard', '-mfpu=fpv4-sp-d16',
                  '-Wall', '-Wextra', '-Werror', '-Os')


@pytest.fixture(scope='module')
def images(tmp_path_factory):
    h.require_tools(h.qemu_board.ARM_GCC, 'make')
    build = tmp_path_factory.mktemp('firmware')
    result = h.run(['make', '-C', h.FIRMWARE_DIR, '-j2', 'all', 'V=1', f'BUILD={build}'])
    return build, result.stdout


def test_every_file_is_compiled_with_the_required_flags(images):
    _, output = images
    lines = [line for line in output.splitlines() if line.startswith('arm-none-eabi-gcc')
             and ' -c ' in line]
    sources = {m.group(1) for m in _COMPILE.finditer(output)}
    assert {'src/protocol.c', 'src/watchdog.c', 'src/app.c', 'nucleo/board.c',
            'qemu/board.c', 'src/plant_model.c', 'common/startup.c'} <= sources
    for line in lines:
        flags = line.split()
        missing = [flag for flag in REQUIRED_FLAGS if flag not in flags]
        assert not missing, f'{missing} missing in: {line}'


@pytest.mark.parametrize('image', ['nucleo', 'qemu'])
def test_image_size_and_vector_table(images, image):
    build, output = images
    reports = {m.group(1): tuple(int(g) for g in m.groups()[1:]) for m in
               _REPORT.finditer(output)}
    flash, flash_total, ram, ram_total = reports[image]
    print(f'\nfirmware {image}: flash {flash} B ({100 * flash / flash_total:.1f} % of '
          f'{flash_total // 1024} KB, limit {FLASH_LIMIT // 1024} KB), RAM {ram} B '
          f'({100 * ram / ram_total:.1f} % of {ram_total // 1024} KB, limit '
          f'{RAM_LIMIT // 1024} KB)')
    assert (flash_total, ram_total) == (512 * 1024, 128 * 1024)
    assert 0 < flash <= FLASH_LIMIT
    assert 0 < ram <= RAM_LIMIT
    directory = os.path.join(build, image)
    for suffix in ('elf', 'bin', 'map'):
        assert os.path.getsize(os.path.join(directory, f'solartrack.{suffix}')) > 0
    with open(os.path.join(directory, 'solartrack.bin'), 'rb') as f:
        binary = f.read()
    # What st-flash writes at 0x08000000: the initial stack pointer, then Reset_Handler.
    stack, reset = struct.unpack_from('<II', binary)
    assert stack == RAM_END
    assert reset & 1 and FLASH_ORIGIN <= reset - 1 < FLASH_ORIGIN + len(binary)
    assert len(binary) <= flash + 16


def test_a_warning_fails_the_build(tmp_path):
    """-Werror is live: a source with an unused variable does not compile."""
    h.require_tools(h.qemu_board.ARM_GCC, 'make')
    source = tmp_path / 'warn.c'
    source.write_text('int f(void) { int unused; return 0; }\n', encoding='utf-8')
    flags = subprocess.run(['make', '-s', '-C', h.FIRMWARE_DIR, 'print-cflags'],
                           capture_output=True, text=True, check=True, timeout=60).stdout.split()
    assert '-Werror' in flags
    result = subprocess.run([h.qemu_board.ARM_GCC, *flags, '-c', str(source), '-o',
                             str(tmp_path / 'warn.o')], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode != 0
    assert 'unused' in result.stderr


def test_sim_params_header_matches_the_python_configuration():
    """firmware/src/sim_params.h is what tools/gen_sim_params.py writes today."""
    script = os.path.join(h.FIRMWARE_DIR, 'tools', 'gen_sim_params.py')
    result = subprocess.run([sys.executable, script, '--check'], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
