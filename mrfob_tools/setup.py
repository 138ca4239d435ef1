"""Build script for the mrfob_tools ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'mrfob_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='mrfob developers',
    maintainer_email='mrfob-dev@example.org',
    description='Recording, analysis, passivity analysis and the paper reproduction.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'reproduce = mrfob_tools.reproduce:main',
            'passivity = mrfob_tools.passivity_cli:main',
            'record = mrfob_tools.record_node:main',
            'analyze = mrfob_tools.analyze.cli:main',
            'compare = mrfob_tools.analyze.cli:compare_main',
            'stack = mrfob_tools.stack:main',
            'experiment = mrfob_tools.experiment:main',
            'live_tuning = mrfob_tools.live_tuning:main',
            'presets = mrfob_tools.presets:main',
            'identify = mrfob_tools.identification.cli:main',
            'tune = mrfob_tools.tuning.cli:main',
            'close_loop = mrfob_tools.tuning.close_loop:main',
            'bringup = mrfob_tools.bringup:main',
            'compose = mrfob_tools.compose:entry',
            'arm_experiment = mrfob_tools.arm.cli:main',
        ],
    },
)
