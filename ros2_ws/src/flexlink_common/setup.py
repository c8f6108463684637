from setuptools import find_packages, setup

package_name = 'flexlink_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='flexlink developers',
    maintainer_email='flexlink-dev@example.com',
    description='What every flexlink package shares: the error root, parameter tables with one '
                'bounds type, and the rclpy parameter, QoS and executor helpers.',
    license='Apache-2.0',
)
