"""Build script for the mrfob_control ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'mrfob_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='mrfob developers',
    maintainer_email='mrfob-dev@example.org',
    description='PD force control with the MR-FOB and its baselines.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = mrfob_control.ros.entry:controller',
            'reference = mrfob_control.ros.entry:reference',
        ],
    },
)
