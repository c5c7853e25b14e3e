"""`ros2 param set`, `get` and `describe` without ros2cli: the same rcl_interfaces service calls, made from a
client node of its own in a child process on the test's DDS domain.

    python param_client.py '[["set", "env_node", "rate", "5.0"], ["get", "env_node", "rate"]]'

prints one JSON list, a result per call: set -> {"successful", "reason"}, get -> {"value"},
describe -> {"read_only", "description", "additional_constraints"}. A value is parsed from its text as
`ros2 param set` parses it (YAML)."""
import json
import sys

SERVICE_TIMEOUT_S = 20.0


def call(node, executor, service_type, service, request):
    import rclpy
    client = node.create_client(service_type, service)
    if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
        raise SystemExit(f"param_client: no service {service}")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, executor=executor, timeout_sec=SERVICE_TIMEOUT_S)
    node.destroy_client(client)
    if future.result() is None:
        raise SystemExit(f"param_client: {service} did not answer")
    return future.result()


def run_call(node, executor, operation, node_name, name, *value):
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
    from rclpy.parameter import get_parameter_value, parameter_value_to_python
    if operation == "set":
        request = SetParameters.Request(parameters=[Parameter(name=name, value=get_parameter_value(value[0]))])
        result = call(node, executor, SetParameters, f"/{node_name}/set_parameters", request).results[0]
        return {"successful": result.successful, "reason": result.reason}
    if operation == "get":
        response = call(node, executor, GetParameters, f"/{node_name}/get_parameters",
                        GetParameters.Request(names=[name]))
        return {"value": parameter_value_to_python(response.values[0]) if response.values else None}
    described = call(node, executor, DescribeParameters, f"/{node_name}/describe_parameters",
                     DescribeParameters.Request(names=[name])).descriptors[0]
    return {"read_only": described.read_only, "description": described.description,
            "additional_constraints": described.additional_constraints}


def main(calls):
    from mtaps_ros.nodes import dds_profile
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    dds_profile.apply()
    rclpy.init()
    node = Node("param_client")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        results = [run_call(node, executor, *c) for c in calls]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(results, default=list))


if __name__ == "__main__":
    main(json.loads(sys.argv[1]))
