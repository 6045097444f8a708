"""Cognitive layer of the Aifi architecture.

It will hold event extraction, the level and vertical MDP states and
Q-learning (plain Python, no ``rclpy`` import) and ``planner_node``, the thin
``rclpy`` wrapper around them (DESIGN.md section 1).
"""
